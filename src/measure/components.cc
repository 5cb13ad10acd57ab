#include "components.h"

#include <algorithm>

namespace optikin::measure {

int LabelComponents(const std::uint8_t* mask, int width, int height, std::size_t stride,
                    std::vector<int>* labels, std::vector<Component>* components) {
  const std::size_t w = std::size_t(std::max(width, 0)), h = std::size_t(std::max(height, 0));
  labels->assign(w * h, 0);
  components->clear();
  if (w == 0 || h == 0) return 0;
  // One pass of provisional labels with union-find (each set's root its smallest label: the
  // label of its first pixel in raster order), then the roots numbered in that order.
  std::vector<int> parent = {0};
  auto find = [&](int x) {
    while (parent[std::size_t(x)] != x) {
      parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
      x = parent[std::size_t(x)];
    }
    return x;
  };
  int* out = labels->data();
  for (std::size_t y = 0; y < h; ++y) {
    const std::uint8_t* row = mask + y * stride;
    int* lab = out + y * w;
    const int* above = y > 0 ? lab - w : nullptr;
    for (std::size_t x = 0; x < w; ++x) {
      if (!row[x]) continue;
      int l = 0;
      auto join = [&](int n) {
        if (n == 0) return;
        n = find(n);
        if (l == 0) {
          l = n;
        } else if (n != l) {
          const int lo = std::min(l, n), hi = std::max(l, n);
          parent[std::size_t(hi)] = lo;
          l = lo;
        }
      };
      if (x > 0) join(lab[x - 1]);
      if (above) {
        if (x > 0) join(above[x - 1]);
        join(above[x]);
        if (x + 1 < w) join(above[x + 1]);
      }
      if (l == 0) {
        l = int(parent.size());
        parent.push_back(l);
      }
      lab[x] = l;
    }
  }
  std::vector<int> final_label(parent.size(), 0);
  int n = 0;
  for (std::size_t k = 1; k < parent.size(); ++k) {
    const int root = find(int(k));
    if (root == int(k)) final_label[k] = ++n;
  }
  components->resize(std::size_t(n));
  std::vector<int> right(std::size_t(n), -1), bottom(std::size_t(n), -1);
  std::vector<long long> sum_x(std::size_t(n), 0), sum_y(std::size_t(n), 0);
  for (Component& c : *components) c.left = c.top = -1;
  for (std::size_t y = 0; y < h; ++y) {
    int* lab = out + y * w;
    for (std::size_t x = 0; x < w; ++x) {
      if (!lab[x]) continue;
      const int f = final_label[std::size_t(find(lab[x]))];
      lab[x] = f;
      const std::size_t i = std::size_t(f - 1);
      Component& c = (*components)[i];
      if (c.area == 0) c.top = int(y);  // rows come in order: the first pixel is the top
      if (c.left < 0 || int(x) < c.left) c.left = int(x);
      right[i] = std::max(right[i], int(x));
      bottom[i] = int(y);
      ++c.area;
      sum_x[i] += (long long)x;
      sum_y[i] += (long long)y;
    }
  }
  for (std::size_t i = 0; i < components->size(); ++i) {
    Component& c = (*components)[i];
    c.width = right[i] - c.left + 1;
    c.height = bottom[i] - c.top + 1;
    c.cx = double(sum_x[i]) / c.area;
    c.cy = double(sum_y[i]) / c.area;
  }
  return n;
}

}  // namespace optikin::measure

#include "texture.h"

#include <algorithm>
#include <utility>

namespace optikin::sim {

Texture Texture::Noise(int n, std::uint64_t seed, int octaves, double persistence) {
  Texture t;
  t.n = n;
  t.v.assign(std::size_t(n) * n, 0.0f);
  double amp = 1.0, total = 0.0;
  for (int o = 0; o < octaves; ++o) {
    const int cells = std::max(2, n >> (octaves - 1 - o));  // coarse to fine, tileable
    const double scale = double(cells) / n;
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        const double fx = x * scale, fy = y * scale;
        const int x0 = int(fx), y0 = int(fy);
        const double ax = fx - x0, ay = fy - y0;
        const double sx = ax * ax * (3 - 2 * ax), sy = ay * ay * (3 - 2 * ay);
        auto g = [&](int i, int j) { return Hash01(i % cells, j % cells, seed + 7919 * o); };
        const double a = g(x0, y0) + sx * (g(x0 + 1, y0) - g(x0, y0));
        const double b = g(x0, y0 + 1) + sx * (g(x0 + 1, y0 + 1) - g(x0, y0 + 1));
        t.v[std::size_t(y) * n + x] += float(amp * (a + sy * (b - a)));
      }
    }
    total += amp;
    amp *= persistence;
  }
  for (float& f : t.v) f = float(f / total);
  return t;
}

MipTexture::MipTexture(Texture base) {
  if (base.n == 0) return;
  levels.push_back(std::move(base));
  while (levels.back().n > 8) {
    const Texture& up = levels.back();
    Texture down;
    down.n = up.n / 2;
    down.v.resize(std::size_t(down.n) * down.n);
    for (int y = 0; y < down.n; ++y)
      for (int x = 0; x < down.n; ++x) {
        const std::size_t a = std::size_t(2 * y) * up.n + 2 * x, b = a + std::size_t(up.n);
        down.v[std::size_t(y) * down.n + x] =
            0.25f * (up.v[a] + up.v[a + 1] + up.v[b] + up.v[b + 1]);
      }
    levels.push_back(std::move(down));
  }
}

}  // namespace optikin::sim

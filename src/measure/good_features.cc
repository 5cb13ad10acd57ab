#include "good_features.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>

namespace optikin::measure {

std::vector<cv::Point2f> GoodFeatures(const cv::Mat& img, const cv::Mat& mask, const cv::Rect& area,
                                      int max_count, double quality, double min_dist) {
  constexpr int kBlock = 2;            // half the block
  constexpr int kMargin = kBlock + 2;  // Sobel's pixel, the block, the 3 x 3 maximum
  std::vector<cv::Point2f> out;
  if (area.width <= 0 || area.height <= 0) return out;
  // The area with its margin, the image's edge reflected (OpenCV's default border).
  const cv::Rect ext(area.x - kMargin, area.y - kMargin, area.width + 2 * kMargin,
                     area.height + 2 * kMargin);
  const cv::Rect in = ext & cv::Rect(0, 0, img.cols, img.rows);
  cv::Mat pad;
  cv::copyMakeBorder(img(in), pad, in.y - ext.y, ext.br().y - in.br().y, in.x - ext.x,
                     ext.br().x - in.br().x, cv::BORDER_REFLECT_101);
  // Gradients on the area grown by kMargin - 1, their products summed over the block on the
  // area grown by 1 (separably: 5 rows per column, then 5 columns).
  const int gw = ext.width - 2, gh = ext.height - 2;
  std::vector<std::int32_t> gxx(std::size_t(gw * gh)), gxy(gxx.size()), gyy(gxx.size());
  for (int y = 0; y < gh; ++y) {
    const std::uint8_t* r0 = pad.ptr<std::uint8_t>(y);
    const std::uint8_t* r1 = pad.ptr<std::uint8_t>(y + 1);
    const std::uint8_t* r2 = pad.ptr<std::uint8_t>(y + 2);
    std::int32_t* oxx = &gxx[std::size_t(y * gw)];
    std::int32_t* oxy = &gxy[std::size_t(y * gw)];
    std::int32_t* oyy = &gyy[std::size_t(y * gw)];
    for (int x = 0; x < gw; ++x) {
      const std::int32_t dx = (r0[x + 2] - r0[x]) + 2 * (r1[x + 2] - r1[x]) + (r2[x + 2] - r2[x]);
      const std::int32_t dy =
          (r2[x] - r0[x]) + 2 * (r2[x + 1] - r0[x + 1]) + (r2[x + 2] - r0[x + 2]);
      oxx[x] = dx * dx;
      oxy[x] = dx * dy;
      oyy[x] = dy * dy;
    }
  }
  const int sw = area.width + 2, sh = area.height + 2;  // the scores: the area grown by 1
  std::vector<float> score(std::size_t(sw * sh));
  std::vector<std::int32_t> cxx(static_cast<std::size_t>(gw), 0), cxy(cxx.size(), 0),
      cyy(cxx.size(), 0);
  std::vector<float> sa(static_cast<std::size_t>(sw)), sb(sa.size()), sc(sa.size());
  for (int y = 0; y < sh; ++y) {
    // Column sums over the block's rows y .. y + 4 of the gradients (score row y is centred
    // on gradient row y + 2).
    if (y == 0) {
      for (int k = 0; k < 2 * kBlock + 1; ++k)
        for (int x = 0; x < gw; ++x) {
          const std::size_t i = std::size_t(k * gw + x);
          cxx[std::size_t(x)] += gxx[i];
          cxy[std::size_t(x)] += gxy[i];
          cyy[std::size_t(x)] += gyy[i];
        }
    } else {
      const std::size_t add = std::size_t((y + 2 * kBlock) * gw), sub = std::size_t((y - 1) * gw);
      for (int x = 0; x < gw; ++x) {
        cxx[std::size_t(x)] += gxx[add + std::size_t(x)] - gxx[sub + std::size_t(x)];
        cxy[std::size_t(x)] += gxy[add + std::size_t(x)] - gxy[sub + std::size_t(x)];
        cyy[std::size_t(x)] += gyy[add + std::size_t(x)] - gyy[sub + std::size_t(x)];
      }
    }
    // Row sums over the block's columns x .. x + 4, then the smaller eigenvalue (both loops
    // free of carried sums, so they vectorise).
    for (int x = 0; x < sw; ++x) {
      std::int32_t a = 0, b = 0, c = 0;
      for (int k = 0; k <= 2 * kBlock; ++k) {
        a += cxx[std::size_t(x + k)];
        b += cxy[std::size_t(x + k)];
        c += cyy[std::size_t(x + k)];
      }
      sa[std::size_t(x)] = float(a);
      sb[std::size_t(x)] = float(b);
      sc[std::size_t(x)] = float(c);
    }
    float* s = &score[std::size_t(y * sw)];
    for (int x = 0; x < sw; ++x) {
      const float h = 0.5f * (sa[std::size_t(x)] - sc[std::size_t(x)]), b = sb[std::size_t(x)];
      s[x] = 0.5f * (sa[std::size_t(x)] + sc[std::size_t(x)]) - std::sqrt(h * h + b * b);
    }
  }
  struct Candidate {
    float score;
    int x, y;
  };
  std::vector<Candidate> cand;
  // The 3 x 3 maxima: each score row's maximum over 3 columns, then over 3 rows (loops without
  // branches, which vectorise); like OpenCV, none on the area's outer ring.
  std::vector<float> row_max(score.size(), 0.0f);
  for (int r = 0; r < sh; ++r) {
    const float* sr = &score[std::size_t(r * sw)];
    float* h = &row_max[std::size_t(r * sw)];
    for (int x = 1; x + 1 < sw; ++x) h[x] = std::max(std::max(sr[x - 1], sr[x]), sr[x + 1]);
  }
  std::vector<std::uint8_t> keep(static_cast<std::size_t>(area.width));
  for (int y = 1; y + 1 < area.height; ++y) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(area.y + y) + area.x;
    const float* s = &score[std::size_t((y + 1) * sw + 1)];
    const float* up = &row_max[std::size_t(y * sw + 1)];
    const float* mid = up + sw;
    const float* down = mid + sw;
    for (int x = 0; x < area.width; ++x)
      keep[std::size_t(x)] =
          (m[x] != 0) & (s[x] > 0) & (s[x] >= std::max(std::max(up[x], mid[x]), down[x]));
    for (int x = 1; x + 1 < area.width; ++x)
      if (keep[std::size_t(x)]) cand.push_back({s[x], area.x + x, area.y + y});
  }
  if (cand.empty()) return out;
  auto stronger = [](const Candidate& p, const Candidate& q) {
    return p.score > q.score || (p.score == q.score && (p.y < q.y || (p.y == q.y && p.x < q.x)));
  };
  // The floor: `quality` times the corner ranked max_count / 4 + 1 (the 21st of 80), not the
  // strongest: a few corners far stronger than the tread's own (a correction marker at the
  // arc's edge, a cable or a glint in front of the tread) would set a floor that leaves the
  // wheel a handful of features.
  const std::size_t k_ref = std::min(cand.size() - 1, std::size_t(std::max(0, max_count / 4)));
  std::nth_element(cand.begin(), cand.begin() + long(k_ref), cand.end(), stronger);
  const float floor_score = float(quality) * cand[k_ref].score;
  cand.erase(std::remove_if(cand.begin(), cand.end(),
                            [&](const Candidate& c) { return c.score < floor_score; }),
             cand.end());
  std::sort(cand.begin(), cand.end(), stronger);
  // Spacing on a grid of min_dist cells: a point's neighbours sit in its 3 x 3 cells.
  const int cell = std::max(1, int(std::ceil(min_dist)));
  const int cw = area.width / cell + 1, ch = area.height / cell + 1;
  std::vector<std::vector<cv::Point2f>> grid(std::size_t(cw * ch));
  const float d2 = float(min_dist * min_dist);
  for (const Candidate& k : cand) {
    if (int(out.size()) >= max_count) break;
    const int gx = (k.x - area.x) / cell, gy = (k.y - area.y) / cell;
    bool free = true;
    for (int yy = std::max(0, gy - 1); free && yy <= std::min(ch - 1, gy + 1); ++yy)
      for (int xx = std::max(0, gx - 1); free && xx <= std::min(cw - 1, gx + 1); ++xx)
        for (const cv::Point2f& q : grid[std::size_t(yy * cw + xx)]) {
          const float dx = q.x - float(k.x), dy = q.y - float(k.y);
          if (dx * dx + dy * dy < d2) {
            free = false;
            break;
          }
        }
    if (!free) continue;
    const cv::Point2f p(float(k.x), float(k.y));
    grid[std::size_t(gy * cw + gx)].push_back(p);
    out.push_back(p);
  }
  return out;
}

}  // namespace optikin::measure

// Resampling the fisheye image onto a grid (a tag's rectified view, a wheel's unrolled tread),
// for the measurer: the grid's cells projected into the image, then the image read there.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "optikin/camera/camera.h"

namespace optikin::measure {

// Cells between the projected nodes of a grid (below). The mapping is smooth: interpolating
// between nodes this far apart errs by under 0.01 px on the views and treads.
constexpr int kGridStep = 4;

// The image pixel of each cell of a grid, for Resample: `mx` and `my` hold the pixel relative to
// `roi`'s corner, `roi` the part of the image sampling the map reads (within the image; empty
// when the grid sees none of it).
struct GridMap {
  cv::Mat mx, my;  // CV_32F
  cv::Rect roi;
};

// The part of a `width` x `height` image that bilinear sampling reads for pixels in
// [x0, x1] x [y0, y1], and `pad` pixels more each way.
cv::Rect ReadRegion(double x0, double x1, double y0, double y1, int pad, int width, int height);

// The pixel of each cell of a rows x cols grid, `point(x, y)` giving the camera-frame point (or
// ray) of cell (x, y) (x the column): projected every kGridStep cells and interpolated
// bilinearly in between, directly where a node does not project. Cells that do not project get
// the pixel (-10, -10), which reads nothing.
//
// Each value is its pixel minus roi's corner, which is exact in float (an integer subtracted
// from a float of under 2^24), so the sampling is the same as through the whole image. When
// every node projects, every cell lies within the nodes' bounds, so roi comes from those (a
// pixel wider than it need be, for the float rounding in the interpolation) before the map is
// written; otherwise it comes from the cells, afterwards.
template <typename F>
void ProjectGrid(const camera::Camera& cam, int rows, int cols, F&& point, GridMap* map) {
  const int gr = (rows - 1) / kGridStep + 2, gc = (cols - 1) / kGridStep + 2;
  std::vector<Vec2d> node(std::size_t(gr * gc));
  std::vector<char> ok(std::size_t(gr * gc));
  bool all_ok = true;
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (int gy = 0; gy < gr; ++gy)
    for (int gx = 0; gx < gc; ++gx) {
      const std::size_t k = std::size_t(gy * gc + gx);
      ok[k] = cam.Project(Vec3d(point(double(gx * kGridStep), double(gy * kGridStep))), &node[k]);
      all_ok = all_ok && ok[k];
      if (ok[k]) {
        x0 = std::min(x0, node[k][0]);
        x1 = std::max(x1, node[k][0]);
        y0 = std::min(y0, node[k][1]);
        y1 = std::max(y1, node[k][1]);
      }
    }
  float ox = 0, oy = 0;
  if (all_ok) {
    map->roi = ReadRegion(x0, x1, y0, y1, 1, cam.width(), cam.height());
    ox = float(map->roi.x);
    oy = float(map->roi.y);
  }
  map->mx.create(rows, cols, CV_32F);
  map->my.create(rows, cols, CV_32F);
  std::vector<float> ru(static_cast<std::size_t>(gc)), rv(static_cast<std::size_t>(gc));  // row y
  std::vector<char> rok(static_cast<std::size_t>(gc));
  for (int y = 0; y < rows; ++y) {
    const int gy = y / kGridStep;
    const float fy = float(y - gy * kGridStep) / kGridStep;
    for (int gx = 0; gx < gc; ++gx) {
      const std::size_t k = std::size_t(gy * gc + gx), k2 = k + std::size_t(gc);
      rok[std::size_t(gx)] = ok[k] && ok[k2];
      ru[std::size_t(gx)] = float((1 - fy) * node[k][0] + fy * node[k2][0]);
      rv[std::size_t(gx)] = float((1 - fy) * node[k][1] + fy * node[k2][1]);
    }
    float* ou = map->mx.ptr<float>(y);
    float* ov = map->my.ptr<float>(y);
    if (all_ok) {  // a loop without branches
      for (int x = 0; x < cols; ++x) {
        const std::size_t gx = std::size_t(x / kGridStep);
        const float fx = float(x - int(gx) * kGridStep) / kGridStep;
        const float u = ru[gx] + fx * (ru[gx + 1] - ru[gx]);
        const float v = rv[gx] + fx * (rv[gx + 1] - rv[gx]);
        ou[x] = u - ox;
        ov[x] = v - oy;
      }
      continue;
    }
    for (int x = 0; x < cols; ++x) {
      const std::size_t gx = std::size_t(x / kGridStep);
      const float fx = float(x - int(gx) * kGridStep) / kGridStep;
      if (rok[gx] && rok[gx + 1]) {
        ou[x] = ru[gx] + fx * (ru[gx + 1] - ru[gx]);
        ov[x] = rv[gx] + fx * (rv[gx + 1] - rv[gx]);
        continue;
      }
      Vec2d uv;
      if (!cam.Project(Vec3d(point(double(x), double(y))), &uv)) uv = Vec2d(-10, -10);
      ou[x] = float(uv[0]);
      ov[x] = float(uv[1]);
    }
  }
  if (all_ok) return;
  // The region from the cells, the (-10, -10) of those that do not project included (it then
  // reaches the image's corner).
  double cx0, cx1, cy0, cy1;
  cv::minMaxLoc(map->mx, &cx0, &cx1);
  cv::minMaxLoc(map->my, &cy0, &cy1);
  map->roi = ReadRegion(cx0, cx1, cy0, cy1, 0, cam.width(), cam.height());
  map->mx -= float(map->roi.x);
  map->my -= float(map->roi.y);
}

// The grey image (RGB weighted as cv::COLOR_RGB2GRAY; then through `lut`, 256 entries, unless
// null) sampled bilinearly at each cell of the map, 0 outside the image: cv::remap's
// INTER_LINEAR with BORDER_CONSTANT 0, on the map's region only.
cv::Mat Resample(const cv::Mat& rgb, const GridMap& map, const std::uint8_t* lut);

}  // namespace optikin::measure

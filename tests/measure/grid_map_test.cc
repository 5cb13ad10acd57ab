// The measurer's grid resampling (src/measure/grid_map.h): the projected grid is the camera's
// projection of every cell to a hundredth of a pixel (exactly where nodes do not project), and
// resampling on the map's region gives, byte for byte, what cv::remap gives on the whole image.
// Both ways of finding the region are covered: a grid whose nodes all project, and one that
// reaches past the lens.
#include "measure/grid_map.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "optikin/io/rover_io.h"

namespace optikin::measure {
namespace {

const camera::Camera& Cam() {
  static const camera::Camera c =
      io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml").camera;
  return c;
}

// A pinhole view of n x n cells of `f` px per unit, looking along `dir`.
struct View {
  Eigen::Matrix3d R;
  double f, c;
  Vec3d Ray(double x, double y) const { return R * Vec3d((x - c) / f, (y - c) / f, 1.0); }
};

// The lens's scale at a direction [px per radian], the larger of its two.
double PixelsPerRadian(const Vec3d& dir) {
  const Vec3d z = dir.normalized();
  Vec3d x = Vec3d::UnitX() - z.x() * z;
  x.normalize();
  const Vec3d y = z.cross(x);
  Vec2d a, b, c;
  const double e = 1e-5;
  EXPECT_TRUE(Cam().Project(z, &a) && Cam().Project(Vec3d(z + e * x), &b) &&
              Cam().Project(Vec3d(z + e * y), &c));
  return std::max((b - a).norm(), (c - a).norm()) / e;
}

View MakeView(const Vec3d& dir, double f, int n) {
  View v;
  const Vec3d z = dir.normalized();
  Vec3d x = Vec3d::UnitX() - z.x() * z;
  x.normalize();
  v.R << x, z.cross(x), z;
  v.f = f;
  v.c = 0.5 * (n - 1);
  return v;
}

cv::Mat RandomImage(unsigned seed) {
  std::mt19937 rng(seed);
  cv::Mat rgb(Cam().height(), Cam().width(), CV_8UC3);
  for (int y = 0; y < rgb.rows; ++y) {
    auto* p = rgb.ptr<std::uint8_t>(y);
    for (int x = 0; x < 3 * rgb.cols; ++x) p[x] = std::uint8_t(rng());
  }
  return rgb;
}

struct Checked {
  int cells = 0, direct = 0, unprojected = 0;  // direct: projected one by one, off the nodes
};

// The map against the projection of every cell, and the resampling against cv::remap over the
// whole image through the same (absolute) pixels.
Checked Check(const camera::Camera& cam, const View& v, int n, const cv::Mat& rgb,
              const std::uint8_t* lut, double tol_px) {
  GridMap map;
  ProjectGrid(
      cam, n, n, [&](double x, double y) { return v.Ray(x, y); }, &map);
  EXPECT_EQ(map.mx.size(), cv::Size(n, n));
  EXPECT_EQ(map.roi & cv::Rect(0, 0, cam.width(), cam.height()), map.roi);
  Checked out;
  cv::Mat ax(n, n, CV_32F), ay(n, n, CV_32F);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      // Exact: the region's corner added back.
      ax.at<float>(y, x) = map.mx.at<float>(y, x) + float(map.roi.x);
      ay.at<float>(y, x) = map.my.at<float>(y, x) + float(map.roi.y);
      const Vec2d got(ax.at<float>(y, x), ay.at<float>(y, x));
      Vec2d want;
      ++out.cells;
      if (!cam.Project(v.Ray(x, y), &want)) {
        EXPECT_EQ(got, Vec2d(-10, -10)) << x << " " << y;
        ++out.unprojected;
        continue;
      }
      // Off the nodes, a cell equal to its projection was projected directly.
      if ((x % kGridStep || y % kGridStep) && float(got[0]) == float(want[0]) &&
          float(got[1]) == float(want[1]))
        ++out.direct;
      EXPECT_LT((got - want).norm(), tol_px) << x << " " << y;
    }
  cv::Mat grey, want;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  if (lut) cv::LUT(grey, cv::Mat(1, 256, CV_8U, const_cast<std::uint8_t*>(lut)), grey);
  cv::remap(grey, want, ax, ay, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  const cv::Mat got = Resample(rgb, map, lut);
  EXPECT_EQ(cv::countNonZero(got != want), 0);
  return out;
}

TEST(GridMap, ViewsAcrossTheLensResampleAsRemapOnTheWholeImage) {
  const cv::Mat rgb = RandomImage(3);
  std::array<std::uint8_t, 256> lut;
  for (int i = 0; i < 256; ++i) lut[std::size_t(i)] = std::uint8_t((i * i) / 255);
  int views = 0;
  // At the lens's own scale, as the measurer makes them: the interpolation within 0.01 px.
  for (double off_axis_deg : {0.0, 35.0, 70.0, 88.0})
    for (int n : {24, 97, 161}) {
      const double a = DegToRad(off_axis_deg);
      const Vec3d dir(std::sin(a), 0.3 * std::sin(a), std::cos(a));
      const View v = MakeView(dir, PixelsPerRadian(dir), n);
      const Checked c = Check(Cam(), v, n, rgb, views % 2 ? lut.data() : nullptr, 0.01);
      EXPECT_EQ(c.unprojected, 0);
      ++views;
    }
  EXPECT_EQ(views, 12);
}

TEST(GridMap, AGridReachingPastTheLensIsProjectedDirectlyThere) {
  // A pinhole camera and a view across its 90 degree edge: the nodes beyond it do not project,
  // so the cells beside them are projected one by one, and the region comes from the cells.
  camera::PinholeRadTan::Params k;
  k << 400, 400, 639.5, 511.5, 0, 0, 0, 0, 0;
  const camera::Camera pinhole(camera::PinholeRadTan(k), 1280, 1024);
  const cv::Mat rgb = RandomImage(5);
  const int n = 97;
  const double a = DegToRad(75.0);
  const View v = MakeView(Vec3d(-std::sin(a), 0.2, std::cos(a)), 100.0, n);
  // (The interpolation is not checked here: by a node far out along the pinhole's asymptote
  // it is nothing like the projection.)
  const Checked c = Check(pinhole, v, n, rgb, nullptr, 1e9);
  EXPECT_GT(c.unprojected, 0);
  EXPECT_GT(c.direct, 50) << "cells beside the failed nodes projected directly";
  EXPECT_LT(c.unprojected, c.cells);
}

TEST(GridMap, AGridOutsideTheImageReadsNothing) {
  // Behind the camera: nothing projects, the region is empty (or holds no cell) and every
  // cell is 0.
  const View v = MakeView(Vec3d(0.1, 0, -1), 300.0, 40);
  GridMap map;
  ProjectGrid(
      Cam(), 40, 40, [&](double x, double y) { return v.Ray(x, y); }, &map);
  const cv::Mat out = Resample(RandomImage(9), map, nullptr);
  EXPECT_EQ(cv::countNonZero(out), 0);
}

TEST(GridMap, ReadRegionCoversBilinearReadsWithinTheImage) {
  EXPECT_EQ(ReadRegion(10.5, 20.2, 3.0, 4.0, 0, 100, 50), cv::Rect(9, 2, 14, 4));
  EXPECT_EQ(ReadRegion(10.5, 20.2, 3.0, 4.0, 1, 100, 50), cv::Rect(8, 1, 16, 6));
  EXPECT_EQ(ReadRegion(-30, 5, -4, 1, 0, 100, 50), cv::Rect(0, 0, 7, 3));
  EXPECT_EQ(ReadRegion(90, 130, 45, 60, 0, 100, 50), cv::Rect(89, 44, 11, 6));
  EXPECT_TRUE(ReadRegion(200, 230, 10, 20, 0, 100, 50).empty());
}

}  // namespace
}  // namespace optikin::measure

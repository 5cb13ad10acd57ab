// The unrolled treads (src/measure/tread.h): every wheel of the default rover gets a grid of
// about one image pixel per cell; the cells marked seen are exactly those that face the camera
// inside the image, and they read the image there (a flat grey frame reads one level and, its
// lighting divided out, the flow's level); and the row levels are the means, medians and low
// quantiles they claim to be.
#include "measure/tread.h"

#include <gtest/gtest.h>

#include "measure/rendered.h"

namespace optikin::measure {
namespace {

using kinematics::Rigid3d;
using testing_rendered::Rig;

std::vector<Rigid3d> Poses(const std::vector<double>& q) {
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(Rig().rover, q.data(), &poses);
  return poses;
}

TEST(Tread, EveryWheelHasAboutOneImagePixelPerCell) {
  const Linearizer lin;
  const Treads treads(Rig().rover, Rig().camera, TreadOptions(), lin);
  ASSERT_EQ(treads.wheels().size(), 4u);
  const std::vector<double> zero(std::size_t(Rig().rover.num_states()), 0.0);
  const auto poses = Poses(zero);
  for (std::size_t wi = 0; wi < 4; ++wi) {
    const TreadWheel& w = treads.wheels()[wi];
    const auto [dphi, dx] = treads.Step(wi);
    ASSERT_GT(dphi, 0);
    ASSERT_GT(dx, 0);
    const Rigid3d T = treads.CamFromWheelZero(poses, w);
    // The tread's point that faces the camera most, and its neighbours one cell away.
    double best = -1, phi = 0;
    for (int k = 0; k < 720; ++k) {
      const double a = 2 * kPi * k / 720, f = Treads::Facing(T, w, a, 0);
      if (f > best) best = f, phi = a;
    }
    ASSERT_GT(best, 0.15);
    Vec2d p, pr, pc;
    ASSERT_TRUE(Rig().camera.Project(Vec3d(T * Treads::TreadPoint(w, phi, 0)), &p));
    ASSERT_TRUE(Rig().camera.Project(Vec3d(T * Treads::TreadPoint(w, phi + dphi, 0)), &pr));
    ASSERT_TRUE(Rig().camera.Project(Vec3d(T * Treads::TreadPoint(w, phi, dx)), &pc));
    EXPECT_GT((pr - p).norm(), 0.6) << w.link;
    EXPECT_LT((pr - p).norm(), 1.4) << w.link;
    EXPECT_GT((pc - p).norm(), 0.6) << w.link;
    EXPECT_LT((pc - p).norm(), 1.4) << w.link;
  }
}

TEST(Tread, SeenCellsAreThoseFacingTheCameraInTheImageAndReadIt) {
  const Linearizer lin;
  const Treads treads(Rig().rover, Rig().camera, TreadOptions(), lin);
  const std::vector<double> q = {0.1, 0.02, -0.06, -0.01, 0.25, -0.25, 0.3, 0.6, 0.9, 1.2};
  const auto poses = Poses(q);
  const cv::Mat grey(Rig().camera.height(), Rig().camera.width(), CV_8UC3,
                     cv::Scalar(128, 128, 128));
  const std::vector<Unrolled> unrolled = treads.UnrollAll(grey, poses);
  ASSERT_EQ(unrolled.size(), 4u);
  for (std::size_t wi = 0; wi < 4; ++wi) {
    const Unrolled& u = unrolled[wi];
    ASSERT_TRUE(u.valid);
    const Rigid3d T = treads.CamFromWheelZero(poses, treads.wheels()[wi]);
    int seen = 0, disagree = 0;
    for (int i = 0; i < u.lin.rows; ++i)
      for (int j = 0; j < u.lin.cols; ++j) {
        const double phi = treads.Phi(u, i, wi), x = treads.X(u, j, wi);
        Vec2d px;
        const bool in =
            Rig().camera.Project(Vec3d(T * Treads::TreadPoint(treads.wheels()[wi], phi, x)), &px) &&
            Rig().camera.InImage(px);
        const bool facing = Treads::Facing(T, treads.wheels()[wi], phi, x) > 0.15;
        const bool marked = u.seen.at<std::uint8_t>(i, j) != 0;
        // Cells within a hair of the 0.15 cosine may fall either way.
        const double margin = std::abs(Treads::Facing(T, treads.wheels()[wi], phi, x) - 0.15);
        if (marked != (in && facing) && margin > 1e-6) ++disagree;
        if (!marked) continue;
        ++seen;
        EXPECT_FLOAT_EQ(u.lin.at<float>(i, j), lin.lut[128]);
        EXPECT_EQ(u.img.at<std::uint8_t>(i, j), 80);  // the lighting divided out
        EXPECT_GE(i, u.seen_r0);
        EXPECT_LE(i, u.seen_r1);
      }
    EXPECT_EQ(disagree, 0) << "wheel " << wi;
    EXPECT_GT(seen, 1000) << "wheel " << wi;
  }
}

TEST(Tread, RowLevelsAreWhatTheyClaim) {
  Unrolled u;
  u.lin = cv::Mat(9, 50, CV_32F);
  u.seen = cv::Mat(9, 50, CV_8U, cv::Scalar(255));
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 50; ++j) u.lin.at<float>(i, j) = float(i + 1) * float(j + 1);
  u.seen.row(4).setTo(0);  // a row with no seen cell is left out of the windows
  // Per row only (half 0): the mean, the median and the 10th percentile of 1..50 times the row.
  const std::vector<float> mean = Treads::RowLevels(u, -1, 0, true);
  const std::vector<float> median = Treads::RowLevels(u, 0.5, 0, false);
  const std::vector<float> low = Treads::RowLevels(u, 0.1, 0, false);
  for (int i = 0; i < 9; ++i) {
    if (i == 4) {
      EXPECT_EQ(mean[4], 0);
      EXPECT_EQ(low[4], 0);
      continue;
    }
    EXPECT_FLOAT_EQ(mean[std::size_t(i)], 25.5f * float(i + 1));
    EXPECT_FLOAT_EQ(median[std::size_t(i)], 26.0f * float(i + 1));  // the 25th of 0..49
    EXPECT_FLOAT_EQ(low[std::size_t(i)], 6.0f * float(i + 1));      // the 5th of 0..49
  }
  // Over rows i +- 1: the mean of the rows' means, the median of their medians.
  const std::vector<float> mean3 = Treads::RowLevels(u, -1, 1, true);
  const std::vector<float> median3 = Treads::RowLevels(u, 0.5, 1, false);
  EXPECT_FLOAT_EQ(mean3[1], 25.5f * 2);
  EXPECT_FLOAT_EQ(mean3[3], 25.5f * 3.5f);  // rows 2 and 3 (row 4 has none)
  EXPECT_FLOAT_EQ(median3[6], 26.0f * 7);
}

}  // namespace
}  // namespace optikin::measure

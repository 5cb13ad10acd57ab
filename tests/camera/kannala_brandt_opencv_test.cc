// Kannala-Brandt against cv::fisheye, which implements the same model: identical below 90 degrees
// off axis; beyond 90 degrees (where cv::fisheye's atan(r / z) loses the sign of z) optikin is
// checked against the model's own formula instead.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>

#include "camera/test_cameras.h"
#include "optikin/camera/kannala_brandt.h"

namespace optikin::camera {
namespace {

class KannalaBrandtVsOpenCv : public ::testing::Test {
 protected:
  const KannalaBrandt kb_ = testing::TestCamera<KannalaBrandt>::Make();
  cv::Matx33d K() const {
    const auto& p = kb_.params();
    return cv::Matx33d(p[0], 0, p[2], 0, p[1], p[3], 0, 0, 1);
  }
  cv::Vec4d D() const {
    const auto& p = kb_.params();
    return cv::Vec4d(p[4], p[5], p[6], p[7]);
  }
  // Points at angles off axis uniformly in [lo, hi] degrees, random azimuth and range.
  std::vector<Vec3d> Points(double lo_deg, double hi_deg, int n, unsigned seed) const {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> t(DegToRad(lo_deg), DegToRad(hi_deg));
    std::uniform_real_distribution<double> phi(-kPi, kPi), range(0.2, 3.0);
    std::vector<Vec3d> out;
    for (int i = 0; i < n; ++i) {
      const double a = t(rng), f = phi(rng), r = range(rng);
      out.emplace_back(r * std::sin(a) * std::cos(f), r * std::sin(a) * std::sin(f),
                       r * std::cos(a));
    }
    return out;
  }
};

TEST_F(KannalaBrandtVsOpenCv, ProjectionMatchesProjectPointsBelow90Degrees) {
  const std::vector<Vec3d> pts = Points(0.0, 89.5, 5000, 1);
  std::vector<cv::Point3d> cv_pts;
  for (const auto& p : pts) cv_pts.emplace_back(p[0], p[1], p[2]);
  std::vector<cv::Point2d> cv_uv;
  cv::fisheye::projectPoints(cv_pts, cv_uv, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K(), D());
  double worst = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Vec2d uv;
    ASSERT_TRUE(kb_.Project(pts[i], &uv));
    worst = std::max(worst, (uv - Vec2d(cv_uv[i].x, cv_uv[i].y)).norm());
  }
  EXPECT_LT(worst, 1e-9) << "max difference to cv::fisheye::projectPoints [px]";
}

TEST_F(KannalaBrandtVsOpenCv, UnprojectionMatchesUndistortPointsBelow90Degrees) {
  const std::vector<Vec3d> pts = Points(0.0, 85.0, 3000, 2);
  std::vector<cv::Point2d> pixels;
  for (const auto& p : pts) {
    Vec2d uv;
    ASSERT_TRUE(kb_.Project(p, &uv));
    pixels.emplace_back(uv[0], uv[1]);
  }
  std::vector<cv::Point2d> normalised;
  cv::fisheye::undistortPoints(
      pixels, normalised, K(), D(), cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-15));
  double worst_px = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Vec3d b;
    ASSERT_TRUE(kb_.Unproject(Vec2d(pixels[i].x, pixels[i].y), &b));
    // Compare where each unprojection projects back to, in pixels.
    const Vec3d cv_ray(normalised[i].x, normalised[i].y, 1.0);
    Vec2d a, c;
    ASSERT_TRUE(kb_.Project(b, &a));
    ASSERT_TRUE(kb_.Project(cv_ray, &c));
    worst_px = std::max(worst_px, (a - c).norm());
  }
  EXPECT_LT(worst_px, 1e-9) << "max difference to cv::fisheye::undistortPoints [px]";
}

TEST_F(KannalaBrandtVsOpenCv, BeyondNinetyDegreesFollowsTheModelFormula) {
  const auto& p = kb_.params();
  const std::vector<Vec3d> pts = Points(90.5, RadToDeg(kb_.max_theta()) - 0.5, 2000, 3);
  for (const Vec3d& pt : pts) {
    ASSERT_LT(pt[2], 0);  // behind the image plane: a pinhole or cv::fisheye cannot see it
    Vec2d uv;
    ASSERT_TRUE(kb_.Project(pt, &uv));
    const double r = std::hypot(pt[0], pt[1]);
    const double theta = kPi - std::atan(r / -pt[2]);  // explicit, without atan2
    const double t2 = theta * theta;
    const double d = theta * (1 + t2 * (p[4] + t2 * (p[5] + t2 * (p[6] + t2 * p[7]))));
    const Vec2d expected(p[0] * d * pt[0] / r + p[2], p[1] * d * pt[1] / r + p[3]);
    EXPECT_LT((uv - expected).norm(), 1e-9);
    // The pixel lies on the same side of the centre as the point.
    EXPECT_GT((uv[0] - p[2]) * pt[0] + (uv[1] - p[3]) * pt[1], 0);
    Vec3d b;
    ASSERT_TRUE(kb_.Unproject(uv, &b));
    EXPECT_NEAR(b.dot(pt.normalized()), 1.0, 1e-12);
  }
}

TEST_F(KannalaBrandtVsOpenCv, OpenCvLosesTheSignOfZBeyondNinetyDegrees) {
  // Documents why optikin does not delegate to cv::fisheye for a downward fisheye: a point
  // 97 degrees off axis lands on the opposite side of the image in cv::fisheye.
  const double t = DegToRad(97);
  const cv::Point3d pt(std::sin(t), 0, std::cos(t));
  std::vector<cv::Point2d> cv_uv;
  cv::fisheye::projectPoints(std::vector<cv::Point3d>{pt}, cv_uv, cv::Vec3d(0, 0, 0),
                             cv::Vec3d(0, 0, 0), K(), D());
  Vec2d uv;
  ASSERT_TRUE(kb_.Project(Vec3d(pt.x, pt.y, pt.z), &uv));
  EXPECT_GT(uv[0], kb_.params()[2]);
  EXPECT_GT((uv - Vec2d(cv_uv[0].x, cv_uv[0].y)).norm(), 10.0)
      << "cv::fisheye now agrees beyond 90 degrees: the comparison range can be widened";
}

}  // namespace
}  // namespace optikin::camera

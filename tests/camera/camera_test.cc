// The run-time camera: model choice, validation, batch calls, field of view.
#include "optikin/camera/camera.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "camera/test_cameras.h"

namespace optikin::camera {
namespace {

using testing::MakeTestCamera;

TEST(Camera, RejectsInvalidParametersAndSizes) {
  KannalaBrandt::Params p;
  p << -300, 300, 640, 512, 0, 0, 0, 0;
  EXPECT_THROW(Camera(KannalaBrandt(p), 1280, 1024), std::invalid_argument);
  p[0] = 300;
  EXPECT_NO_THROW(Camera(KannalaBrandt(p), 1280, 1024));
  EXPECT_THROW(Camera(KannalaBrandt(p), 0, 1024), std::invalid_argument);
  p[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Camera(KannalaBrandt(p), 1280, 1024), std::invalid_argument);

  DoubleSphere::Params d;
  d << 300, 300, 640, 512, 0.1, 1.5;  // alpha outside [0, 1]
  try {
    Camera(DoubleSphere(d), 1280, 1024);
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("alpha"), std::string::npos) << e.what();
  }
}

TEST(Camera, DispatchesToTheModelItHolds) {
  const Camera cam = MakeTestCamera<DoubleSphere>();
  EXPECT_EQ(cam.model_name(), "double_sphere");
  const DoubleSphere ds = testing::TestCamera<DoubleSphere>::Make();
  const Vec3d p(0.3, -0.2, 0.9);
  Vec2d a, b;
  ASSERT_TRUE(cam.Project(p, &a));
  ASSERT_TRUE(ds.Project(p, &b));
  EXPECT_EQ(a, b);
}

TEST(Camera, BatchCallsMatchSingleCalls) {
  const Camera cam = MakeTestCamera<KannalaBrandt>();
  std::vector<Vec3d> pts = {{0, 0, 1}, {0.5, 0.1, 0.2}, {0.2, 0.3, -0.2}, {0, 0, -1}, {0, 0, 0}};
  std::vector<Vec2d> uv;
  std::vector<unsigned char> valid;
  cam.ProjectMany(pts, &uv, &valid);
  ASSERT_EQ(uv.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Vec2d single;
    const bool ok = cam.Project(pts[i], &single);
    EXPECT_EQ(bool(valid[i]), ok) << i;
    if (ok) {
      EXPECT_EQ(uv[i], single);
    } else {
      EXPECT_TRUE(std::isnan(uv[i][0]));
    }
  }
  std::vector<Vec3d> bearings;
  cam.UnprojectMany(uv, &bearings, &valid);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!valid[i]) continue;
    EXPECT_NEAR(bearings[i].dot(pts[i].normalized()), 1.0, 1e-12) << i;
  }
  EXPECT_EQ(std::count(valid.begin(), valid.end(), 1), 3);
}

TEST(Camera, InImageUsesOpenCvPixelCentres) {
  const Camera cam = MakeTestCamera<PinholeRadTan>();  // 752 x 480
  EXPECT_TRUE(cam.InImage(Vec2d(-0.5, -0.5)));
  EXPECT_FALSE(cam.InImage(Vec2d(-0.51, 0)));
  EXPECT_TRUE(cam.InImage(Vec2d(751.49, 479.49)));
  EXPECT_FALSE(cam.InImage(Vec2d(751.5, 0)));
}

TEST(Camera, FieldOfViewOfAnEquidistantFisheye) {
  // Pure equidistant: d = theta, so the centre row spans (width / 2) / f rad either side.
  KannalaBrandt::Params p;
  p << 200, 200, 399.5, 299.5, 0, 0, 0, 0;
  const Camera cam(KannalaBrandt(p), 800, 600);
  const FieldOfView fov = ComputeFieldOfView(cam, 1);
  EXPECT_NEAR(fov.horizontal_rad, 799.0 / 200.0, 1e-9);
  EXPECT_NEAR(fov.vertical_rad, 599.0 / 200.0, 1e-9);
  EXPECT_NEAR(fov.max_angle_rad, std::hypot(399.5, 299.5) / 200.0, 1e-9);
  EXPECT_DOUBLE_EQ(fov.valid_fraction, 1.0);
}

TEST(Camera, KannalaBrandtDomainEndsWhereTheDistortionFolds) {
  // d(theta) = theta (1 - theta^2 / 3): d' = 1 - theta^2 = 0 at theta = 1.
  KannalaBrandt::Params p;
  p << 300, 300, 640, 512, -1.0 / 3.0, 0, 0, 0;
  const KannalaBrandt kb(p);
  EXPECT_NEAR(kb.max_theta(), 1.0, 1e-9);
  Vec2d uv;
  EXPECT_TRUE(kb.Project(Vec3d(std::sin(0.99), 0, std::cos(0.99)), &uv));
  EXPECT_FALSE(kb.Project(Vec3d(std::sin(1.01), 0, std::cos(1.01)), &uv));
}

TEST(Camera, NamedParametersFollowTheModelOrder) {
  const auto named = NamedParameters(MakeTestCamera<DoubleSphere>().model());
  ASSERT_EQ(named.size(), 6u);
  EXPECT_EQ(named[4].first, "xi");
  EXPECT_DOUBLE_EQ(named[4].second, -0.2);
  EXPECT_EQ(named[5].first, "alpha");
}

}  // namespace
}  // namespace optikin::camera

// The rectified views (src/measure/views.h): a view's pixels and rays are inverse to each other,
// and a view made towards a bearing looks along it at the lens's native resolution there (a view
// pixel covers one fisheye pixel's area), from the axis out to the 190-degree lens's rim.
#include "measure/views.h"

#include <gtest/gtest.h>

#include "measure/rendered.h"

namespace optikin::measure {
namespace {

// Bearings from the optical axis out to 88 degrees off it, in several directions.
std::vector<Vec3d> Bearings() {
  std::vector<Vec3d> out;
  for (const double off_deg : {0.0, 30.0, 60.0, 80.0, 88.0})
    for (const double az_deg : {0.0, 70.0, 200.0}) {
      const double t = DegToRad(off_deg), a = DegToRad(az_deg);
      out.push_back(Vec3d(std::sin(t) * std::cos(a), std::sin(t) * std::sin(a), std::cos(t)));
    }
  return out;
}

TEST(Views, PixelsAndRaysAreInverse) {
  for (const Vec3d& b : Bearings()) {
    VirtualView v = ViewTowards(testing_rendered::Rig().camera, 0.4 * b);
    v.n = 61;
    v.c = 30;
    for (const double x : {0.0, 12.5, 30.0, 60.0})
      for (const double y : {0.0, 29.25, 60.0}) {
        const Vec2d px = v.Pixel(0.7 * v.Ray(x, y));  // any point along the ray
        EXPECT_NEAR(px.x(), x, 1e-9);
        EXPECT_NEAR(px.y(), y, 1e-9);
      }
  }
}

TEST(Views, LooksAlongItsBearingAtTheLensNativeResolution) {
  for (const Vec3d& b : Bearings()) {
    VirtualView v = ViewTowards(testing_rendered::Rig().camera, 0.4 * b);
    v.n = 41;
    v.c = 20;
    EXPECT_NEAR((v.Ray(v.c, v.c) - b).norm(), 0, 1e-12);
    EXPECT_NEAR(v.R.determinant(), 1, 1e-12);  // a rotation, no mirror
    // The fisheye's pixels per view pixel about the centre: the area scale is one.
    Vec2d o, ox, oy;
    const double e = 1e-3;
    ASSERT_TRUE(testing_rendered::Rig().camera.Project(v.Ray(v.c, v.c), &o));
    ASSERT_TRUE(testing_rendered::Rig().camera.Project(v.Ray(v.c + e, v.c), &ox));
    ASSERT_TRUE(testing_rendered::Rig().camera.Project(v.Ray(v.c, v.c + e), &oy));
    Mat2d J;
    J.col(0) = (ox - o) / e;
    J.col(1) = (oy - o) / e;
    EXPECT_NEAR(std::abs(J.determinant()), 1, 2e-3) << b.transpose();
  }
}

}  // namespace
}  // namespace optikin::measure

// Measurement noise on the unit sphere: the tangent basis, and pixel covariance mapped onto the
// sphere checked against a seeded Monte Carlo through the real unprojection.
#include "optikin/camera/sphere.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

#include "camera/test_cameras.h"

namespace optikin::camera {
namespace {

using testing::MakeTestCamera;

TEST(TangentBasis, IsOrthonormalRightHandedAndOrthogonalToTheBearing) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 1000; ++i) {
    const Vec3d b = Vec3d(n(rng), n(rng), n(rng)).normalized();
    const Mat32d B = TangentBasis(b);
    EXPECT_NEAR((B.transpose() * B - Mat2d::Identity()).norm(), 0, 1e-12);
    EXPECT_NEAR((B.transpose() * b).norm(), 0, 1e-12);
    EXPECT_NEAR((B.col(0).cross(B.col(1)) - b).norm(), 0, 1e-12);
  }
  for (const Vec3d& b :
       std::vector<Vec3d>{Vec3d::UnitX(), Vec3d::UnitY(), Vec3d::UnitZ(), -Vec3d::UnitZ()}) {
    EXPECT_TRUE(TangentBasis(b).allFinite());
  }
}

TEST(TangentError, IsZeroOnTheBearingAndTheTangentOffsetNearIt) {
  const Vec3d b = Vec3d(0.3, -0.5, 0.8).normalized();
  const Mat32d B = TangentBasis(b);
  EXPECT_NEAR(TangentError(B, Vec3d(2.5 * b)).norm(), 0, 1e-15);
  const Vec2d delta(1e-4, -2e-4);
  const Vec3d p = (b + B * delta).normalized() * 4.0;
  EXPECT_NEAR((TangentError(B, p) - delta).norm(), 0, 1e-11);
  // ceres::Jet flows through.
  using Jet = ceres::Jet<double, 3>;
  const Vec3<Jet> pj(Jet(p[0], 0), Jet(p[1], 1), Jet(p[2], 2));
  const Vec2<Jet> e = TangentError(B, pj);
  EXPECT_NEAR(e[0].a, delta[0], 1e-11);
  EXPECT_TRUE(e[0].v.allFinite());
}

// Empirical covariance of the tangent-plane offsets of unprojected noisy pixels.
Mat2d MonteCarloCovariance(const Camera& cam, const Vec2d& uv, const Mat2d& cov_px,
                           const BearingMeasurement& m, int samples, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  const Mat2d L = cov_px.llt().matrixL();
  Mat2d acc = Mat2d::Zero();
  int used = 0;
  for (int i = 0; i < samples; ++i) {
    const Vec2d noisy = uv + L * Vec2d(n(rng), n(rng));
    Vec3d b;
    if (!cam.Unproject(noisy, &b)) continue;
    const Vec2d d = TangentError(m.tangent_basis, b);
    acc += d * d.transpose();
    ++used;
  }
  return acc / used;
}

TEST(PixelToBearing, CovarianceMatchesMonteCarloAcrossTheFieldOfView) {
  const Camera cam = MakeTestCamera<KannalaBrandt>();
  Mat2d cov_px;
  cov_px << 0.25, 0.05, 0.05, 0.16;
  // From the axis to beyond 90 degrees off axis, where a pinhole model would fail.
  for (double deg : {0.0, 30.0, 60.0, 85.0, 95.0, 110.0}) {
    const double t = DegToRad(deg);
    const Vec3d ray(std::sin(t) * 0.6, std::sin(t) * 0.8, std::cos(t));
    Vec2d uv;
    ASSERT_TRUE(cam.Project(ray, &uv)) << deg;
    BearingMeasurement m;
    ASSERT_TRUE(PixelToBearing(cam, uv, cov_px, &m)) << deg;
    EXPECT_NEAR(m.bearing.dot(ray.normalized()), 1.0, 1e-12);
    const Mat2d mc = MonteCarloCovariance(cam, uv, cov_px, m, 20000, 100 + unsigned(deg));
    // 20000 samples: ~1% relative standard error on each entry.
    EXPECT_NEAR((mc - m.cov_tangent).norm() / m.cov_tangent.norm(), 0, 0.04)
        << "at " << deg << " deg:\npredicted\n"
        << m.cov_tangent << "\nmonte carlo\n"
        << mc;
  }
}

TEST(PixelToBearing, MatchesTheFocalLengthOnTheAxis) {
  // On the axis of an equidistant camera one pixel is 1 / f rad.
  KannalaBrandt::Params p;
  p << 250, 250, 320, 240, 0, 0, 0, 0;
  const Camera cam(KannalaBrandt(p), 640, 480);
  BearingMeasurement m;
  ASSERT_TRUE(PixelToBearing(cam, Vec2d(320, 240), Mat2d::Identity(), &m));
  EXPECT_NEAR(m.cov_tangent(0, 0), 1.0 / (250.0 * 250.0), 1e-15);
  EXPECT_NEAR(m.cov_tangent(1, 1), 1.0 / (250.0 * 250.0), 1e-15);
}

TEST(PixelToBearing, RejectsPixelsOutsideTheValidRegionAndBadCovariances) {
  const Camera cam = MakeTestCamera<DoubleSphere>();
  BearingMeasurement m;
  EXPECT_FALSE(PixelToBearing(cam, Vec2d(1e6, 1e6), Mat2d::Identity(), &m));
  Mat2d bad = Mat2d::Identity();
  bad(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(PixelToBearing(cam, Vec2d(640, 512), bad, &m));
}

TEST(TangentFromPixelJacobian, MatchesFiniteDifferencesOfUnproject) {
  for (const Camera& cam : {MakeTestCamera<KannalaBrandt>(), MakeTestCamera<DoubleSphere>(),
                            MakeTestCamera<Unified>(), MakeTestCamera<ExtendedUnified>(),
                            MakeTestCamera<Scaramuzza>(), MakeTestCamera<PinholeRadTan>()}) {
    for (const Vec2d& uv : {Vec2d(cam.width() * 0.5, cam.height() * 0.5),
                            Vec2d(cam.width() * 0.15, cam.height() * 0.7),
                            Vec2d(cam.width() * 0.8, cam.height() * 0.2)}) {
      Vec3d b;
      ASSERT_TRUE(cam.Unproject(uv, &b)) << cam.model_name();
      const Mat32d B = TangentBasis(b);
      Mat2d M;
      ASSERT_TRUE(TangentFromPixelJacobian(cam, b, B, &M));
      const double h = 1e-4;
      for (int c = 0; c < 2; ++c) {
        Vec2d du = Vec2d::Zero();
        du[c] = h;
        Vec3d bp, bm;
        ASSERT_TRUE(cam.Unproject(uv + du, &bp));
        ASSERT_TRUE(cam.Unproject(uv - du, &bm));
        const Vec2d fd = (TangentError(B, bp) - TangentError(B, bm)) / (2 * h);
        EXPECT_NEAR((fd - M.col(c)).norm(), 0, 1e-6 * M.norm()) << cam.model_name();
      }
    }
  }
}

}  // namespace
}  // namespace optikin::camera

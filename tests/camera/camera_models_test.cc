// Every camera model, in float and double: round trips over the whole valid image, bearings
// through project/unproject, analytic Jacobians against ceres::Jet and finite differences, and
// out-of-domain input reported rather than passed on as NaN.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "camera/test_cameras.h"

namespace optikin::camera {
namespace {

using testing::TestCamera;

template <typename M>
class CameraModelTest : public ::testing::Test {
 protected:
  using Model = M;
  using ScalarT = typename M::Scalar;
  static constexpr bool kIsDouble = std::is_same_v<ScalarT, double>;
  // Round-trip tolerance [px]: a few ulps of the pixel coordinate times the conditioning.
  static double PixelTolerance() { return kIsDouble ? 1e-7 : 5e-3; }

  const M model_ = TestCamera<M>::Make();
  const int width_ = TestCamera<M>::kWidth;
  const int height_ = TestCamera<M>::kHeight;

  // Bearings spread over the sphere whose projection lands on the image.
  template <typename S = ScalarT>
  std::vector<Vec3<S>> BearingsOnImage(int count, unsigned seed) const {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0, 1);
    std::vector<Vec3<S>> out;
    for (int tries = 0; tries < 200 * count && int(out.size()) < count; ++tries) {
      const Vec3d b = Vec3d(n(rng), n(rng), n(rng)).normalized();
      Vec2<S> uv;
      const Vec3<S> bs = b.cast<S>();
      if (!model_.Project(bs, &uv)) continue;
      if (uv[0] < 0 || uv[1] < 0 || uv[0] > width_ - 1 || uv[1] > height_ - 1) continue;
      out.push_back(bs);
    }
    return out;
  }
};

using Models =
    ::testing::Types<KannalaBrandtT<double>, KannalaBrandtT<float>, DoubleSphereT<double>,
                     DoubleSphereT<float>, UnifiedT<double>, UnifiedT<float>,
                     ExtendedUnifiedT<double>, ExtendedUnifiedT<float>, ScaramuzzaT<double>,
                     ScaramuzzaT<float>, PinholeRadTanT<double>, PinholeRadTanT<float>>;
TYPED_TEST_SUITE(CameraModelTest, Models);

TYPED_TEST(CameraModelTest, ParametersAreValid) { EXPECT_EQ(this->model_.Validate(), ""); }

TYPED_TEST(CameraModelTest, RoundTripOverTheWholeValidImage) {
  using S = typename TestFixture::ScalarT;
  long valid = 0, total = 0;
  double worst = 0;
  for (int v = 0; v < this->height_; v += 3) {
    for (int u = 0; u < this->width_; u += 3) {
      ++total;
      const Vec2<S> uv = Vec2<S>(static_cast<S>(u), static_cast<S>(v));
      Vec3<S> b;
      if (!this->model_.Unproject(uv, &b)) continue;
      ++valid;
      ASSERT_NEAR(double(b.norm()), 1.0, this->kIsDouble ? 1e-12 : 1e-6) << "at " << u << "," << v;
      Vec2<S> back;
      ASSERT_TRUE(this->model_.Project(b, &back))
          << "unprojected pixel " << u << "," << v << " does not project back";
      worst = std::max(worst, double((back - uv).norm()));
    }
  }
  EXPECT_LT(worst, this->PixelTolerance());
  // Every model here sees most of its image; an empty loop would prove nothing.
  EXPECT_GT(double(valid) / double(total), 0.5) << valid << " of " << total << " pixels valid";
}

TYPED_TEST(CameraModelTest, BearingsSurviveProjectAndUnproject) {
  using S = typename TestFixture::ScalarT;
  const auto bearings = this->BearingsOnImage(2000, 7);
  ASSERT_GT(bearings.size(), 1500u);
  for (const Vec3<S>& b : bearings) {
    Vec2<S> uv;
    ASSERT_TRUE(this->model_.Project(b, &uv));
    Vec3<S> back;
    ASSERT_TRUE(this->model_.Unproject(uv, &back)) << "pixel " << uv.transpose();
    const double angle = std::atan2(double(b.cross(back).norm()), double(b.dot(back)));
    // The angle a pixel error stands for grows where the model compresses the view (near the
    // edge of its domain): scale the pixel tolerance by the local radians per pixel.
    Mat23<S> J;
    ASSERT_TRUE(this->model_.Project(b, &uv, &J));
    const Vec3d bd = b.template cast<double>().normalized();
    const Vec3d e1 = bd.unitOrthogonal(), e2 = bd.cross(e1);
    Mat32d B;
    B << e1, e2;
    const double rad_per_px = (J.template cast<double>() * B).inverse().norm();
    EXPECT_LT(angle, this->PixelTolerance() * rad_per_px + 1e-15) << "bearing " << b.transpose();
  }
}

TYPED_TEST(CameraModelTest, ProjectionIsScaleInvariant) {
  using S = typename TestFixture::ScalarT;
  for (const Vec3<S>& b : this->BearingsOnImage(200, 11)) {
    Vec2<S> uv1, uv2;
    ASSERT_TRUE(this->model_.Project(b, &uv1));
    ASSERT_TRUE(this->model_.Project(Vec3<S>(S(3.7) * b), &uv2));
    EXPECT_LT(double((uv1 - uv2).norm()), this->PixelTolerance());
  }
}

TYPED_TEST(CameraModelTest, AnalyticJacobianMatchesJet) {
  using S = typename TestFixture::ScalarT;
  if constexpr (TestFixture::kIsDouble) {
    using Jet = ceres::Jet<double, 3>;
    for (const Vec3<S>& b : this->BearingsOnImage(500, 13)) {
      const Vec3d p = 0.8 * b;
      Vec2d uv;
      Mat23d J;
      ASSERT_TRUE(this->model_.Project(p, &uv, &J));
      Vec3<Jet> pj(Jet(p[0], 0), Jet(p[1], 1), Jet(p[2], 2));
      Vec2<Jet> uvj;
      ASSERT_TRUE(this->model_.Project(pj, &uvj));
      for (int r = 0; r < 2; ++r) {
        EXPECT_NEAR(uvj[r].a, uv[r], 1e-9);
        for (int c = 0; c < 3; ++c)
          EXPECT_NEAR(uvj[r].v[c], J(r, c), 1e-7 * (1 + std::abs(J(r, c))))
              << "d uv" << r << " / d p" << c << " at " << p.transpose();
      }
    }
  }
}

TYPED_TEST(CameraModelTest, AnalyticJacobianMatchesFiniteDifferences) {
  using S = typename TestFixture::ScalarT;
  if constexpr (TestFixture::kIsDouble) {
    const double h = 1e-6;
    for (const Vec3<S>& b : this->BearingsOnImage(300, 17)) {
      Vec2d uv;
      Mat23d J;
      ASSERT_TRUE(this->model_.Project(Vec3d(b), &uv, &J));
      for (int c = 0; c < 3; ++c) {
        Vec3d dp = Vec3d::Zero();
        dp[c] = h;
        Vec2d up, um;
        ASSERT_TRUE(this->model_.Project(Vec3d(b + dp), &up));
        ASSERT_TRUE(this->model_.Project(Vec3d(b - dp), &um));
        const Vec2d fd = (up - um) / (2 * h);
        for (int r = 0; r < 2; ++r) EXPECT_NEAR(fd[r], J(r, c), 1e-4 * (1 + std::abs(J(r, c))));
      }
    }
  }
}

TYPED_TEST(CameraModelTest, JacobianNearTheOpticalAxisIsFinite) {
  using S = typename TestFixture::ScalarT;
  for (const Vec3<S>& p : {Vec3<S>(S(0), S(0), S(1)), Vec3<S>(S(1e-12), S(-1e-12), S(1)),
                           Vec3<S>(S(1e-5), S(2e-5), S(1))}) {
    Vec2<S> uv;
    Mat23<S> J;
    ASSERT_TRUE(this->model_.Project(p, &uv, &J));
    EXPECT_TRUE(J.allFinite()) << J;
    EXPECT_TRUE(uv.allFinite());
  }
}

TYPED_TEST(CameraModelTest, OutOfDomainInputIsReportedNotNaN) {
  using S = typename TestFixture::ScalarT;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  Vec2<S> uv(S(-7), S(-7));
  EXPECT_FALSE(this->model_.Project(Vec3<S>::Zero().eval(), &uv));
  EXPECT_FALSE(this->model_.Project(Vec3<S>(nan, S(0), S(1)), &uv));
  // Straight behind the camera is outside every model's domain here.
  EXPECT_FALSE(this->model_.Project(Vec3<S>(S(0), S(0), S(-1)), &uv));
  EXPECT_EQ(uv, Vec2<S>(S(-7), S(-7))) << "a failed projection must leave its output alone";

  Vec3<S> b(S(5), S(5), S(5));
  EXPECT_FALSE(this->model_.Unproject(Vec2<S>(nan, S(10)), &b));
  EXPECT_FALSE(this->model_.Unproject(Vec2<S>(S(1e7), S(-1e7)), &b));
  EXPECT_EQ(b, Vec3<S>(S(5), S(5), S(5)));
}

}  // namespace
}  // namespace optikin::camera

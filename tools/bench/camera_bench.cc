// Project and unproject cost per point for every camera model, with cv::fisheye on the same
// points in the same run, and analytic against autodiff (ceres::Jet) Jacobians.
//
//   build/tools/bench/optikin_camera_bench --benchmark_min_time=0.2
//
// The `per_point` counter is the time for one point (seconds, printed with SI prefixes: 45n = 45
// ns).
#include <benchmark/benchmark.h>
#include <ceres/jet.h>

#include <opencv2/calib3d.hpp>
#include <random>

#include "camera/test_cameras.h"

namespace optikin::camera {
namespace {

constexpr int kPoints = 4096;

template <typename M>
const std::vector<Vec3d>& Bearings() {
  static const std::vector<Vec3d> pts = [] {
    const M model = testing::TestCamera<M>::Make();
    std::mt19937 rng(42);
    std::normal_distribution<double> n(0, 1);
    std::vector<Vec3d> out;
    while (int(out.size()) < kPoints) {
      const Vec3d b = Vec3d(n(rng), n(rng), n(rng)).normalized();
      Vec2d uv = Vec2d::Zero();
      if (model.Project(b, &uv) && uv[0] >= 0 && uv[1] >= 0 &&
          uv[0] < testing::TestCamera<M>::kWidth && uv[1] < testing::TestCamera<M>::kHeight)
        out.push_back(b);
    }
    return out;
  }();
  return pts;
}

template <typename M>
std::vector<Vec2d> Pixels() {
  const M model = testing::TestCamera<M>::Make();
  std::vector<Vec2d> px;
  for (const Vec3d& b : Bearings<M>()) {
    Vec2d uv = Vec2d::Zero();
    model.Project(b, &uv);
    px.push_back(uv);
  }
  return px;
}

void PerPoint(benchmark::State& state, int n) {
  state.counters["per_point"] =
      benchmark::Counter(double(n) * double(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

template <typename M>
void BM_Project(benchmark::State& state) {
  const M model = testing::TestCamera<M>::Make();
  const auto& pts = Bearings<M>();
  Vec2d uv = Vec2d::Zero();
  for (auto _ : state) {
    for (const Vec3d& p : pts) {
      benchmark::DoNotOptimize(model.Project(p, &uv));
      benchmark::DoNotOptimize(uv);
    }
  }
  PerPoint(state, kPoints);
}

template <typename M>
void BM_Unproject(benchmark::State& state) {
  const M model = testing::TestCamera<M>::Make();
  const auto px = Pixels<M>();
  Vec3d b = Vec3d::Zero();
  for (auto _ : state) {
    for (const Vec2d& uv : px) {
      benchmark::DoNotOptimize(model.Unproject(uv, &b));
      benchmark::DoNotOptimize(b);
    }
  }
  PerPoint(state, kPoints);
}

template <typename M>
void BM_ProjectAnalyticJacobian(benchmark::State& state) {
  const M model = testing::TestCamera<M>::Make();
  const auto& pts = Bearings<M>();
  Vec2d uv = Vec2d::Zero();
  Mat23d J = Mat23d::Zero();
  for (auto _ : state) {
    for (const Vec3d& p : pts) {
      benchmark::DoNotOptimize(model.Project(p, &uv, &J));
      benchmark::DoNotOptimize(J);
    }
  }
  PerPoint(state, kPoints);
}

template <typename M>
void BM_ProjectJetJacobian(benchmark::State& state) {
  using Jet = ceres::Jet<double, 3>;
  const M model = testing::TestCamera<M>::Make();
  const auto& pts = Bearings<M>();
  Vec2<Jet> uv;
  for (auto _ : state) {
    for (const Vec3d& p : pts) {
      const Vec3<Jet> pj(Jet(p[0], 0), Jet(p[1], 1), Jet(p[2], 2));
      benchmark::DoNotOptimize(model.Project(pj, &uv));
      benchmark::DoNotOptimize(uv);
    }
  }
  PerPoint(state, kPoints);
}

// The run-time camera (std::variant dispatch) on the default fisheye.
void BM_CameraProjectVariant(benchmark::State& state) {
  const Camera cam = testing::MakeTestCamera<KannalaBrandt>();
  const auto& pts = Bearings<KannalaBrandt>();
  Vec2d uv = Vec2d::Zero();
  for (auto _ : state) {
    for (const Vec3d& p : pts) {
      benchmark::DoNotOptimize(cam.Project(p, &uv));
      benchmark::DoNotOptimize(uv);
    }
  }
  PerPoint(state, kPoints);
}

void BM_CameraProjectMany(benchmark::State& state) {
  const Camera cam = testing::MakeTestCamera<KannalaBrandt>();
  const auto& pts = Bearings<KannalaBrandt>();
  std::vector<Vec2d> uv;
  std::vector<unsigned char> valid;
  for (auto _ : state) {
    cam.ProjectMany(pts, &uv, &valid);
    benchmark::DoNotOptimize(uv.data());
  }
  PerPoint(state, kPoints);
}

// cv::fisheye on the same Kannala-Brandt camera and the same points. cv::fisheye cannot take
// points beyond 90 degrees, so it gets those in front of the camera (z > 0) only.
struct OpenCvFisheye {
  cv::Matx33d K;
  cv::Vec4d D;
  std::vector<cv::Point3d> pts;
  std::vector<cv::Point2d> px;
  OpenCvFisheye() {
    const KannalaBrandt kb = testing::TestCamera<KannalaBrandt>::Make();
    const auto& p = kb.params();
    K = cv::Matx33d(p[0], 0, p[2], 0, p[1], p[3], 0, 0, 1);
    D = cv::Vec4d(p[4], p[5], p[6], p[7]);
    for (const Vec3d& b : Bearings<KannalaBrandt>()) {
      if (b[2] <= 0.05) continue;
      pts.emplace_back(b[0], b[1], b[2]);
      Vec2d uv = Vec2d::Zero();
      kb.Project(b, &uv);
      px.emplace_back(uv[0], uv[1]);
    }
  }
};

void BM_OpenCvFisheyeProjectPoints(benchmark::State& state) {
  const OpenCvFisheye cv_cam;
  std::vector<cv::Point2d> out;
  for (auto _ : state) {
    cv::fisheye::projectPoints(cv_cam.pts, out, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv_cam.K,
                               cv_cam.D);
    benchmark::DoNotOptimize(out.data());
  }
  PerPoint(state, int(cv_cam.pts.size()));
}

void BM_OpenCvFisheyeUndistortPoints(benchmark::State& state) {
  const OpenCvFisheye cv_cam;
  std::vector<cv::Point2d> out;
  for (auto _ : state) {
    cv::fisheye::undistortPoints(cv_cam.px, out, cv_cam.K, cv_cam.D);
    benchmark::DoNotOptimize(out.data());
  }
  PerPoint(state, int(cv_cam.px.size()));
}

// The same z > 0 points through optikin, for a like-for-like ratio.
void BM_KannalaBrandtProjectFrontOnly(benchmark::State& state) {
  const OpenCvFisheye cv_cam;
  const KannalaBrandt kb = testing::TestCamera<KannalaBrandt>::Make();
  std::vector<Vec3d> pts;
  for (const auto& p : cv_cam.pts) pts.emplace_back(p.x, p.y, p.z);
  Vec2d uv = Vec2d::Zero();
  for (auto _ : state) {
    for (const Vec3d& p : pts) {
      benchmark::DoNotOptimize(kb.Project(p, &uv));
      benchmark::DoNotOptimize(uv);
    }
  }
  PerPoint(state, int(pts.size()));
}

void BM_KannalaBrandtUnprojectFrontOnly(benchmark::State& state) {
  const OpenCvFisheye cv_cam;
  const KannalaBrandt kb = testing::TestCamera<KannalaBrandt>::Make();
  std::vector<Vec2d> px;
  for (const auto& p : cv_cam.px) px.emplace_back(p.x, p.y);
  Vec3d b = Vec3d::Zero();
  for (auto _ : state) {
    for (const Vec2d& uv : px) {
      benchmark::DoNotOptimize(kb.Unproject(uv, &b));
      benchmark::DoNotOptimize(b);
    }
  }
  PerPoint(state, int(px.size()));
}

#define OPTIKIN_MODEL_BENCHMARKS(M)                  \
  BENCHMARK_TEMPLATE(BM_Project, M);                 \
  BENCHMARK_TEMPLATE(BM_Unproject, M);               \
  BENCHMARK_TEMPLATE(BM_ProjectAnalyticJacobian, M); \
  BENCHMARK_TEMPLATE(BM_ProjectJetJacobian, M)

OPTIKIN_MODEL_BENCHMARKS(KannalaBrandt);
OPTIKIN_MODEL_BENCHMARKS(DoubleSphere);
OPTIKIN_MODEL_BENCHMARKS(Unified);
OPTIKIN_MODEL_BENCHMARKS(ExtendedUnified);
OPTIKIN_MODEL_BENCHMARKS(Scaramuzza);
OPTIKIN_MODEL_BENCHMARKS(PinholeRadTan);
BENCHMARK(BM_CameraProjectVariant);
BENCHMARK(BM_CameraProjectMany);
BENCHMARK(BM_KannalaBrandtProjectFrontOnly);
BENCHMARK(BM_OpenCvFisheyeProjectPoints);
BENCHMARK(BM_KannalaBrandtUnprojectFrontOnly);
BENCHMARK(BM_OpenCvFisheyeUndistortPoints);

}  // namespace
}  // namespace optikin::camera

BENCHMARK_MAIN();

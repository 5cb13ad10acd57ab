// The per-frame estimators on projected frames of the default rover (the measurement counts of a
// rendered frame: 16 tag corners, 8 colour markers, correction markers, ~45 flow tracks per
// wheel): the time for one frame, solve and covariance together. One core.
//   build/tools/bench/optikin_estimate_bench --benchmark_min_time=1 --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "estimate/projected.h"
#include "optikin/estimate/costs.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/estimate/sequential_estimator.h"
#include "optikin/io/rover_io.h"

namespace {

using namespace optikin;

const io::RoverSetup& Rig() {
  static const io::RoverSetup s =
      io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  return s;
}

using testing_projected::StateAt;

// 200 frames at 10 frames/s with realistic noise, made once.
const std::vector<measure::FrameMeasurements>& Frames() {
  static const std::vector<measure::FrameMeasurements> frames = [] {
    std::vector<measure::FrameMeasurements> out;
    std::mt19937_64 rng(1);
    testing_projected::ProjectOptions po;
    po.sigma_px = 0.1;
    po.flow_sigma_px = 0.3;
    po.tracks_per_wheel = 45;
    std::vector<double> prev;
    for (int k = 0; k < 200; ++k) {
      const std::vector<double> x = StateAt(0.1 * k);
      out.push_back(testing_projected::Project(Rig().rover, Rig().camera, x,
                                               k > 0 ? &prev : nullptr, k * 100'000'000LL,
                                               (k - 1) * 100'000'000LL, po, rng));
      prev = x;
    }
    return out;
  }();
  return frames;
}

template <typename Estimator>
void RunFrames(benchmark::State& state) {
  const auto& frames = Frames();
  Estimator est(Rig().rover);
  est.Estimate(frames[0]);
  std::size_t k = 1;
  long residual_count = 0, iterations = 0;
  double solve_ms = 0, covariance_ms = 0;
  for (auto _ : state) {
    if (k == frames.size()) {
      state.PauseTiming();
      est.Reset();
      est.Estimate(frames[0]);
      k = 1;
      state.ResumeTiming();
    }
    const auto e = est.Estimate(frames[k++]);
    residual_count += e.status.num_residuals;
    iterations += e.status.iterations;
    solve_ms += e.status.solve_ms;
    covariance_ms += e.status.covariance_ms;
    benchmark::DoNotOptimize(e.state.data());
  }
  state.counters["residuals"] =
      benchmark::Counter(double(residual_count), benchmark::Counter::kAvgIterations);
  state.counters["solve_us"] =
      benchmark::Counter(solve_ms * 1e3, benchmark::Counter::kAvgIterations);
  state.counters["covariance_us"] =
      benchmark::Counter(covariance_ms * 1e3, benchmark::Counter::kAvgIterations);
  state.counters["solver_iterations"] =
      benchmark::Counter(double(iterations), benchmark::Counter::kAvgIterations);
}

void BM_JointEstimateFrame(benchmark::State& state) { RunFrames<estimate::JointEstimator>(state); }
void BM_SequentialEstimateFrame(benchmark::State& state) {
  RunFrames<estimate::SequentialEstimator>(state);
}
BENCHMARK(BM_JointEstimateFrame)->Unit(benchmark::kMicrosecond);

// One wheel's flow block (20 tracks), residuals and Jacobians: the cost a solver iteration pays
// per wheel.
void BM_WheelFlowCostEvaluate(benchmark::State& state) {
  const auto& f = Frames()[50];
  const auto& rover = Rig().rover;
  const int l = rover.LinkIndex("wheel_fl");
  std::vector<estimate::FlowObservation> tracks;
  for (const auto& m : f.measurements) {
    if (m.type != measure::MeasurementType::kFlow || m.link != l || tracks.size() == 20) continue;
    estimate::FlowObservation o;
    if (!estimate::MakeSphereObservation(m.obs, 3.0, &o)) continue;
    o.bearing_prev = m.bearing_prev;
    o.radius = rover.links[std::size_t(l)].wheel->radius;
    tracks.push_back(o);
  }
  std::vector<double> x = StateAt(5.0), xp = StateAt(4.9);
  estimate::WheelFlowCost cost(std::make_shared<estimate::KinematicsCache>(rover),
                               std::make_shared<estimate::KinematicsCache>(rover),
                               rover.cam_from_mount, rover.JointIndex("wheel_fl"), tracks);
  const int n = rover.num_states();
  std::vector<double> r(std::size_t(cost.num_residuals())),
      j0(std::size_t(cost.num_residuals() * n)), j1(j0.size());
  const double* p[2] = {x.data(), xp.data()};
  double* J[2] = {j0.data(), j1.data()};
  for (auto _ : state) {
    x[6] += 1e-9;  // a new state each time: no cached kinematics
    cost.Evaluate(p, r.data(), J);
    benchmark::DoNotOptimize(r.data());
  }
}
BENCHMARK(BM_WheelFlowCostEvaluate)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SequentialEstimateFrame)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();

// Renderer speed: one 1280 x 1024 frame of the default rover, one thread.
//
//   build/tools/bench/optikin_render_bench --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/sim/renderer.h"
#include "optikin/sim/trajectory.h"

namespace optikin::sim {
namespace {

const io::RoverSetup& Setup() {
  static const io::RoverSetup s =
      io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  return s;
}

void RenderFrames(benchmark::State& state, const RenderOptions& o, bool ground_only = false) {
  kinematics::RoverModel rover = Setup().rover;
  if (ground_only) {
    for (kinematics::Link& l : rover.links) {
      l.boxes.clear();
      l.tags.clear();
      l.colour_markers.clear();
      l.correction_markers.clear();
      l.wheel.reset();
    }
  }
  const Renderer r(rover, Setup().camera, o);
  const Trajectory traj(Setup().rover, PresetOptions("short", 1));
  int k = 0;
  Image im;
  for (auto _ : state) {
    const double t = 0.0667 * (k % 150);
    const std::vector<double> q = traj.StateAt(t);
    r.Render(q.data(), traj.GroundAt(t), {}, std::uint64_t(k++), &im);
    benchmark::DoNotOptimize(im.rgb.data());
  }
  state.counters["ms_per_frame"] = benchmark::Counter(
      double(state.iterations()), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_RenderDefaultRealism(benchmark::State& state) { RenderFrames(state, RenderOptions()); }

void BM_RenderNoSupersampling(benchmark::State& state) {
  RenderOptions o;
  o.supersampling = 1;
  RenderFrames(state, o);
}

void BM_RenderNoShadowsNoSupersampling(benchmark::State& state) {
  RenderOptions o;
  o.supersampling = 1;
  o.shadows = false;
  RenderFrames(state, o);
}

// The ground alone (the rover's parts removed): the floor under every other figure.
void BM_RenderGroundOnly(benchmark::State& state) { RenderFrames(state, RenderOptions(), true); }

void BM_WritePng(benchmark::State& state) {
  const Renderer r(Setup().rover, Setup().camera, RenderOptions());
  const std::vector<double> q(10, 0.0);
  const Image im = r.Render(q.data(), {}, {}, 0);
  for (auto _ : state) io::WriteImage("/tmp/optikin_render_bench.png", im);
  std::remove("/tmp/optikin_render_bench.png");
}

BENCHMARK(BM_RenderDefaultRealism)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderNoSupersampling)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderNoShadowsNoSupersampling)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderGroundOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WritePng)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace optikin::sim

BENCHMARK_MAIN();

// The whole per-frame pipeline (predict, measure, joint estimate with covariance) on rendered
// 1280 x 1024 frames of the default rover (`short` trajectory at 10 frames/s, default realism),
// from decoded frames, on one and two measuring threads, beside full-frame libapriltag detection
// (quad_decimate 2) on the same frames:
//
//   build/tools/bench/optikin_pipeline_bench --benchmark_min_time=2
//
// `optikin bench` prints the same figures (and decoding) for any log.
#include <benchmark/benchmark.h>

#include "optikin/io/rover_io.h"
#include "optikin/replay/pipeline.h"
#include "optikin/sim/renderer.h"
#include "optikin/sim/trajectory.h"

namespace optikin::replay {
namespace {

struct Frames {
  io::RoverSetup setup;
  std::vector<Frame> frames;
};

const Frames& Rendered() {
  static const Frames f = [] {
    Frames out{io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml"), {}};
    const sim::Renderer r(out.setup.rover, out.setup.camera, sim::RenderOptions());
    const sim::Trajectory traj(out.setup.rover, sim::PresetOptions("short", 1));
    for (int k = 0; k < 30; ++k) {
      const double t = 2.0 + k / 10.0;
      Frame frame;
      frame.timestamp_ns = TimestampNs(t * 1e9);
      frame.image = r.Render(traj.StateAt(t).data(), traj.GroundAt(t), {}, std::uint64_t(k));
      out.frames.push_back(std::move(frame));
    }
    return out;
  }();
  return f;
}

// Frames in order, over and over; the pipeline starts afresh at each pass (its first frame
// detects the tags in the whole image, as at start-up).
void BM_Pipeline(benchmark::State& state) {
  const Frames& f = Rendered();
  PipelineOptions o;
  o.measure.threads = int(state.range(0));
  Pipeline pipeline(f.setup, o);
  std::size_t k = 0;
  for (auto _ : state) {
    const std::size_t i = k++ % f.frames.size();
    if (i == 0) pipeline.Reset();
    benchmark::DoNotOptimize(pipeline.Process(f.frames[i]));
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Pipeline)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_FullFrameAprilTag(benchmark::State& state) {
  const Frames& f = Rendered();
  measure::MeasureOptions o;
  o.colour = o.correction = o.flow = false;
  measure::Measurer detector(f.setup.rover, f.setup.camera, o);
  std::size_t k = 0;
  for (auto _ : state) {
    const Frame& frame = f.frames[k++ % f.frames.size()];
    benchmark::DoNotOptimize(detector.Measure(frame.image, frame.timestamp_ns, nullptr));
  }
}
BENCHMARK(BM_FullFrameAprilTag)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace optikin::replay

BENCHMARK_MAIN();

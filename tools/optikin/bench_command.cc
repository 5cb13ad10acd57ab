// `optikin bench [LOG] [--frames N] [--json]`: where a frame's time goes, stage by stage, and
// frames per second on one and two threads, beside full-frame libapriltag detection on the same
// frames (docs/pipeline.md). Without LOG it renders (once, cached) a 1280 x 1024 sample of the
// default rover.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "commands.h"
#include "optikin/core/clock.h"
#include "optikin/core/error.h"
#include "optikin/replay/metrics.h"
#include "optikin/replay/pipeline.h"

namespace optikin::tools {
namespace {

namespace fs = std::filesystem;

struct BenchArgs {
  BagArgs bag;
  std::string log;
  std::string out = "out/bench";
  std::string rover;  // default: the log's; for the sample, calib/rover.yaml
  std::string camera;
  int frames = 60;
  bool json = false;
};

// While alive, what is printed to stdout goes to stderr.
struct StdoutToStderr {
  int saved;
  StdoutToStderr() {
    std::fflush(stdout);
    saved = dup(fileno(stdout));
    dup2(fileno(stderr), fileno(stdout));
  }
  ~StdoutToStderr() {
    std::fflush(stdout);
    dup2(saved, fileno(stdout));
    close(saved);
  }
  StdoutToStderr(const StdoutToStderr&) = delete;
  StdoutToStderr& operator=(const StdoutToStderr&) = delete;
};

double Median(const std::vector<double>& v) { return v.empty() ? 0.0 : replay::Median(v); }

// The pipeline over frames already decoded: per-frame stage times, the wall time of the run
// and the estimates (to compare runs).
struct PipelineRun {
  std::vector<replay::StageTimes> times;
  std::vector<estimate::StateEstimate> estimates;
  double wall_s = 0;
  int estimated = 0;
};

PipelineRun RunDecoded(const io::RoverSetup& setup, const std::vector<replay::Frame>& frames,
                       int threads) {
  replay::PipelineOptions o;
  o.measure.threads = threads;
  replay::Pipeline pipeline(setup, o);
  PipelineRun run;
  const auto t0 = Clock::now();
  for (const replay::Frame& f : frames) {
    replay::FrameResult r = pipeline.Process(f);
    run.times.push_back(r.times);
    if (!r.estimates.empty()) {
      run.estimated += r.estimates[0].status.estimated;
      run.estimates.push_back(std::move(r.estimates[0]));
    }
  }
  run.wall_s = 1e-3 * MsSince(t0);
  return run;
}

// The same from the image files: decoding in turn (ahead = 0) or on another thread.
double FromFilesFps(const io::RoverSetup& setup, const io::Log& log, int ahead, int threads) {
  replay::PipelineOptions o;
  o.measure.threads = threads;
  replay::Pipeline pipeline(setup, o);
  replay::LogFrameSource source(log, ahead);
  const auto t0 = Clock::now();
  const std::size_t n = replay::RunStream(source, pipeline, [](replay::FrameResult&) {});
  return double(n) / (1e-3 * MsSince(t0));
}

bool SameEstimates(const PipelineRun& a, const PipelineRun& b) {
  if (a.estimates.size() != b.estimates.size()) return false;
  for (std::size_t i = 0; i < a.estimates.size(); ++i) {
    const auto &x = a.estimates[i], &y = b.estimates[i];
    if (x.status.estimated != y.status.estimated || x.state.size() != y.state.size()) return false;
    if (x.state.size() > 0 && (x.state != y.state || x.covariance != y.covariance)) return false;
  }
  return true;
}

void RunBench(const BenchArgs& a) {
  if (a.frames < 2)
    throw UsageError("--frames: expected at least 2, got " + std::to_string(a.frames));
  std::string dir = a.log;
  std::string rover = a.rover;
  if (dir.empty()) {
    if (rover.empty()) rover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";
    sim::SynthOptions synth;
    synth.preset = "short";
    synth.fps = 10;
    synth.duration_s = 0.1 * a.frames + 0.2;
    dir = a.out + "/sample";
    fs::create_directories(a.out);
    // With --json stdout is one JSON object: the sample's messages go to stderr.
    std::optional<StdoutToStderr> quiet;
    if (a.json) quiet.emplace();
    EnsureSampleLog(rover, synth, dir, false);
  }
  io::Log log = ReadLogWarning(dir, a.bag);
  const io::RoverSetup setup = LoadRoverSetup(log, rover, a.camera);
  if (log.frames.size() > std::size_t(a.frames)) log.frames.resize(std::size_t(a.frames));
  const std::size_t n = log.frames.size();
  if (n < 2)
    throw InputError(log.is_bag() ? dir : dir + "/cam0/data.csv", "",
                     "at least 2 frames to benchmark");

  // Decoding, timed as a stream decodes (one frame at a time, its memory reused); then the
  // frames decoded again and kept in memory: the pipeline's figures start from decoded frames.
  std::vector<double> decode_ms;
  replay::Frame scratch;
  for (std::size_t i = 0; i < n; ++i) {
    replay::DecodeFrame(log, i, &scratch);
    if (!scratch.error.empty()) throw IoError(scratch.error);
    decode_ms.push_back(scratch.decode_ms);
  }
  std::vector<replay::Frame> frames(n);
  for (std::size_t i = 0; i < n; ++i) {
    frames[i].timestamp_ns = log.frames[i].timestamp_ns;
    replay::DecodeFrame(log, i, &frames[i]);
  }
  const int width = frames[0].image.width, height = frames[0].image.height;

  const PipelineRun one = RunDecoded(setup, frames, 1);
  const PipelineRun two = RunDecoded(setup, frames, 2);
  const bool identical = SameEstimates(one, two);

  // Full-frame libapriltag detection alone (quad_decimate 2, as at start-up), same frames.
  measure::MeasureOptions full;
  full.colour = full.correction = full.flow = false;
  measure::Measurer detector(setup.rover, setup.camera, full);
  std::vector<double> full_ms;
  for (const replay::Frame& f : frames)
    full_ms.push_back(detector.Measure(f.image, f.timestamp_ns, nullptr).times.tags_ms);

  const double files_1 = FromFilesFps(setup, log, 0, 1);
  const double files_2 = FromFilesFps(setup, log, 2, 2);

  // Per-stage medians over the frames after the first (start-up detects tags in the whole frame).
  auto stage = [&](auto get) {
    std::vector<double> v;
    for (std::size_t i = 1; i < one.times.size(); ++i) v.push_back(get(one.times[i]));
    return Median(v);
  };
  nlohmann::ordered_json stages;
  stages["decode"] = Median(decode_ms);
  stages["predict"] = stage([](const replay::StageTimes& t) { return t.predict_ms; });
  stages["apriltag"] = stage([](const replay::StageTimes& t) { return t.measure.tags_ms; });
  stages["colour"] = stage([](const replay::StageTimes& t) { return t.measure.colour_ms; });
  stages["treads"] = stage([](const replay::StageTimes& t) { return t.measure.treads_ms; });
  stages["correction"] = stage([](const replay::StageTimes& t) { return t.measure.correction_ms; });
  stages["flow"] = stage([](const replay::StageTimes& t) { return t.measure.flow_ms; });
  stages["solve"] = stage([](const replay::StageTimes& t) { return t.solve_ms; });
  stages["covariance"] = stage([](const replay::StageTimes& t) { return t.covariance_ms; });
  const double pipeline_ms = stage([](const replay::StageTimes& t) { return t.total_ms; });
  std::vector<double> two_total;
  for (std::size_t i = 1; i < two.times.size(); ++i) two_total.push_back(two.times[i].total_ms);
  const double full_median = Median(full_ms);

  nlohmann::ordered_json j;
  j["log"] = dir;
  j["frames"] = n;
  j["frame_size"] = {width, height};
  j["frames_estimated"] = one.estimated;
  j["stages_ms"] = stages;
  j["pipeline_ms_median"] = pipeline_ms;
  j["pipeline_2threads_ms_median"] = Median(two_total);
  j["fullframe_apriltag_ms_median"] = full_median;
  j["speedup_vs_fullframe_apriltag"] = pipeline_ms > 0 ? full_median / pipeline_ms : 0.0;
  j["fps_1thread"] = double(n) / one.wall_s;
  j["fps_2threads"] = double(n) / two.wall_s;
  j["fps_from_files_1thread"] = files_1;
  j["fps_from_files_2threads"] = files_2;
  j["identical_results_2threads"] = identical;
  j["hardware_threads"] = std::thread::hardware_concurrency();
  if (a.json) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("optikin bench: %s, %zu frames of %dx%d (%d estimated)\n\n", dir.c_str(), n, width,
                height, one.estimated);
    std::printf("stage (median ms per frame, one thread)\n");
    for (const auto& [name, ms] : stages.items())
      std::printf("  %-12s %8.3f\n", name.c_str(), ms.get<double>());
    std::printf("\npipeline from decoded frames: %.2f ms median on one thread, %.2f ms on two\n",
                pipeline_ms, Median(two_total));
    std::printf(
        "full-frame libapriltag (quad_decimate 2) alone: %.2f ms median: %.1fx the pipeline\n",
        full_median, pipeline_ms > 0 ? full_median / pipeline_ms : 0.0);
    std::printf("frames/s from decoded frames: %.0f (1 thread), %.0f (2 threads)\n",
                double(n) / one.wall_s, double(n) / two.wall_s);
    std::printf("frames/s from the image files: %.0f (1 thread), %.0f (2 threads)\n", files_1,
                files_2);
    std::printf("two threads give %s results\n", identical ? "identical" : "DIFFERENT");
  }
  if (!identical)
    throw Error(ErrorCode::kInternal, "the two-thread run differs from the one-thread run");
}

}  // namespace

void RegisterBenchCommand(CLI::App& app) {
  auto a = std::make_shared<BenchArgs>();
  CLI::App* c = app.add_subcommand(
      "bench", "Per-stage times and frames per second, beside full-frame AprilTag detection");
  c->add_option("log", a->log, "Log folder or bag (default: a rendered 1280x1024 sample, cached)");
  AddBagOptions(c, &a->bag);
  c->add_option("--frames", a->frames, "Frames to use (from the start of the log)")
      ->capture_default_str();
  c->add_option("--out", a->out, "Folder for the rendered sample")->capture_default_str();
  c->add_option("--rover", a->rover, "Rover file (default: the log's, or calib/rover.yaml)");
  c->add_option("--camera", a->camera, "Camera file (default: the log's camera.yaml)");
  c->add_flag("--json", a->json, "Print one JSON object instead of the table");
  c->callback([a] { RunBench(*a); });
}

}  // namespace optikin::tools

// `optikin demo`: the README's main job. Renders the built-in sample log (the `short` preset
// through the default rover and camera; cached after the first run), replays it with both
// methods against its reference sensors, prints the poster's table and says where the plots are.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "commands.h"
#include "optikin/core/error.h"
#include "optikin/io/log.h"
#include "optikin/sim/synth.h"

namespace optikin::tools {
namespace {

namespace fs = std::filesystem;

struct DemoArgs {
  std::string rover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";
  std::string out = "out/demo";
  sim::SynthOptions synth;
  bool plots = true;
  bool rerender = false;
  DemoArgs() {
    synth.preset = "short";
    synth.fps = 10;  // the poster's camera rate
    synth.duration_s = 20;
  }
};

std::string ReadAll(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void RunDemo(const DemoArgs& a) {
  const auto start = std::chrono::steady_clock::now();
  if (!fs::is_regular_file(a.rover)) throw IoError(a.rover + ": cannot read the rover file");
  std::printf(
      "optikin demo: a rendered rover log replayed with the joint estimator and the "
      "poster's sequential method, against the rover's own (simulated) sensors\n\n");
  const std::string sample = a.out + "/sample";
  fs::create_directories(a.out);
  EnsureSampleLog(a.rover, a.synth, sample, a.rerender);
  std::printf("\n");
  ReplayRequest r;
  r.log = sample;
  r.out = a.out + "/replay";
  r.plots = a.plots;
  const ReplaySummary s = Replay(r);
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "\ndemo done in %.0f s. Against the reference sensors both methods are limited by "
      "the sensors' own noise (%s/reference/sensors.yaml); the truth table shows what "
      "each method achieves.\n",
      secs, sample.c_str());
  if (!s.plot_error.empty()) std::printf("(no plots: %s)\n", s.plot_error.c_str());
  if (s.interrupted) throw Interrupted();
}

}  // namespace

// What the cached sample was rendered from: a sample is reused only when all of it matches.
std::string SampleStamp(const std::string& rover, const sim::SynthOptions& synth) {
  std::ostringstream s;
  s << "optikin " << OPTIKIN_VERSION << "\npreset " << synth.preset << "\nseed " << synth.seed
    << "\nfps " << synth.fps << "\nduration " << synth.duration_s.value_or(-1) << "\nrover "
    << fs::absolute(rover).lexically_normal().string() << " "
    << fs::last_write_time(rover).time_since_epoch().count() << "\n";
  return s.str();
}

void EnsureSampleLog(const std::string& rover, const sim::SynthOptions& synth,
                     const std::string& dir, bool rerender) {
  const std::string stamp_path = dir + "/demo-stamp.txt";
  const std::string stamp = SampleStamp(rover, synth);
  if (!rerender && fs::exists(stamp_path) && ReadAll(stamp_path) == stamp) {
    try {
      io::ReadLog(dir);
      std::printf("sample log: %s (cached; --rerender renders it again)\n", dir.c_str());
      return;
    } catch (const Error& e) {
      std::printf("sample log: %s is incomplete (%s); rendering it again\n", dir.c_str(), e.what());
    }
  }
  fs::remove_all(dir);
  std::printf("sample log: rendering %.0f s of the `%s` preset at %.0f frames/s into %s\n",
              synth.duration_s.value_or(0), synth.preset.c_str(), synth.fps, dir.c_str());
  std::fflush(stdout);
  const bool tty = isatty(fileno(stderr));
  const sim::SynthResult r = sim::Synthesize(rover, synth, dir, [tty](int done, int total) {
    if (tty || done == total)
      std::fprintf(stderr, "%srender %d/%d frames%s", tty ? "\r" : "", done, total,
                   done == total ? "\n" : "");
  });
  std::printf("sample log: %d frames in %.1f s\n", r.frames_written, r.seconds);
  std::ofstream(stamp_path) << stamp;  // written last: a cut-short render is never reused
}

void RegisterDemoCommand(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  CLI::App* d = app.add_subcommand(
      "demo",
      "Render the built-in sample log and replay it with both methods (the README's "
      "main job)");
  d->add_option("--out", a->out, "Folder for the sample log (sample/) and the replay (replay/)")
      ->capture_default_str();
  d->add_option("--rover", a->rover, "Rover file to render and estimate with")
      ->capture_default_str();
  d->add_option("--duration", *a->synth.duration_s, "Sample length [s]")->capture_default_str();
  d->add_option("--fps", a->synth.fps, "Sample frame rate")->capture_default_str();
  d->add_option("--seed", a->synth.seed, "Sample seed")->capture_default_str();
  d->add_flag("--rerender", a->rerender, "Render the sample again even when cached");
  d->add_flag(
      "--no-plots", [a](std::int64_t) { a->plots = false; }, "Do not draw the plots");
  d->callback([a] { RunDemo(*a); });
}

}  // namespace optikin::tools

// `optikin measure LOG --out DIR`: what the detectors saw, frame by frame
// (docs/measurements.md).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "optikin/core/error.h"
#include "optikin/io/log.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/rover_io.h"
#include "optikin/measure/measurer.h"

namespace optikin::tools {
namespace {

namespace fs = std::filesystem;

struct MeasureArgs {
  BagArgs bag;
  std::string log, out, rover, predict = "reference";
  bool overlay = false;
};

void DrawCross(Image* im, const Vec2d& uv, const std::array<std::uint8_t, 3>& rgb, int r) {
  const int u = int(std::lround(uv[0])), v = int(std::lround(uv[1]));
  for (int d = -r; d <= r; ++d) {
    for (const auto& [x, y] : {std::pair<int, int>{u + d, v}, {u, v + d}}) {
      if (x < 0 || y < 0 || x >= im->width || y >= im->height) continue;
      std::uint8_t* p = im->at(x, y);
      p[0] = rgb[0];
      p[1] = rgb[1];
      p[2] = rgb[2];
    }
  }
}

void Run(const MeasureArgs& a) {
  const io::Log log = ReadLogWarning(a.log, a.bag);
  const io::RoverSetup setup = LoadRoverSetup(log, a.rover, "");
  const io::JointTable* table = nullptr;
  if (a.predict == "reference") {
    if (!log.reference) throw UsageError(a.log + ": no reference/data.csv to predict from");
    table = &*log.reference;
  } else if (a.predict == "truth") {
    if (!log.truth) throw UsageError(a.log + ": no truth/data.csv to predict from");
    table = &*log.truth;
  }
  fs::create_directories(a.out);
  // A second run into the same folder replaces the first one's results whole: its overlays too
  // (a run on another log would otherwise leave frames of the first one beside the new ones).
  std::error_code ec;
  fs::remove(a.out + "/measurements.jsonl", ec);
  fs::remove(a.out + "/measurements.jsonl.partial", ec);
  std::vector<fs::path> old_overlays;
  if (fs::is_directory(a.out + "/overlay", ec))
    for (const auto& e : fs::directory_iterator(a.out + "/overlay", ec))
      if (e.path().extension() == ".png") old_overlays.push_back(e.path());
  for (const fs::path& f : old_overlays) fs::remove(f, ec);
  if (a.overlay) fs::create_directories(a.out + "/overlay");
  measure::Measurer measurer(setup.rover, setup.camera);
  io::MeasurementsWriter writer(a.out + "/measurements.jsonl");
  const bool tty = isatty(STDERR_FILENO);
  std::size_t counts[4] = {0, 0, 0, 0};
  int skipped = 0;
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    const TimestampNs t = log.frames[i].timestamp_ns;
    Image im;
    try {
      im = log.ReadFrame(i);
    } catch (const Error& e) {
      // (The measurer keeps the last frame's treads: the next frame's flow spans the gap.)
      std::fprintf(stderr, "%sskipped frame %lld: %s\n", tty ? "\n" : "", (long long)t, e.what());
      ++skipped;
      continue;
    }
    std::vector<double> q;
    if (table) {
      q = io::InterpolateJoints(*table, setup.rover.state_names, t);
      for (double& v : q)
        if (std::isnan(v)) v = 0;  // a joint the table never reads: its zero
    }
    measure::FrameMeasurements fm;
    try {
      fm = measurer.Measure(im, t, table ? q.data() : nullptr);
    } catch (const InputError& e) {
      std::fprintf(stderr, "%sskipped frame %lld: %s\n", tty ? "\n" : "", (long long)t, e.what());
      ++skipped;
      measurer.Reset();
      continue;
    }
    for (const auto& m : fm.measurements) ++counts[int(m.type)];
    writer.Append(fm);
    if (a.overlay) {
      for (const auto& m : fm.measurements) {
        static const std::array<std::uint8_t, 3> colours[4] = {
            {{255, 0, 255}}, {{0, 255, 255}}, {{255, 255, 0}}, {{0, 255, 0}}};
        DrawCross(&im, m.pixel, colours[int(m.type)],
                  m.type == measure::MeasurementType::kFlow ? 2 : 5);
      }
      io::WriteImage(a.out + "/overlay/" +
                         (log.is_bag() ? std::to_string(log.frames[i].timestamp_ns)
                                       : fs::path(log.frames[i].filename).stem().string()) +
                         ".png",
                     im);
    }
    if (tty || i + 1 == log.frames.size() || i % 50 == 0) {
      std::fprintf(stderr, "%smeasure %zu/%zu frames", tty ? "\r" : "", i + 1, log.frames.size());
      if (!tty || i + 1 == log.frames.size()) std::fprintf(stderr, "\n");
    }
  }
  writer.Close();
  std::printf(
      "%zu frames (%d skipped): %zu tag corners, %zu colour markers, %zu correction markers, %zu "
      "flow tracks\nwrote %s/measurements.jsonl\n",
      log.frames.size(), skipped, counts[0], counts[1], counts[2], counts[3], a.out.c_str());
}

}  // namespace

void RegisterMeasureCommand(CLI::App& app) {
  auto a = std::make_shared<MeasureArgs>();
  CLI::App* c = app.add_subcommand("measure", "What the detectors see in a log, frame by frame");
  c->add_option("log", a->log, "Log folder or bag (.bag, .mcap, .db3)")->required();
  AddBagOptions(c, &a->bag);
  c->add_option("--out", a->out, "Output folder (measurements.jsonl, overlay/)")->required();
  c->add_option("--rover", a->rover, "Rover file (default: the log's rover.yaml)");
  c->add_option("--predict", a->predict,
                "What gates the detectors: reference (the log's sensors), truth, or none "
                "(full-frame tags only)")
      ->check(CLI::IsMember({"reference", "truth", "none"}));
  c->add_flag("--overlay", a->overlay, "Also write each frame with its measurements drawn");
  c->callback([a] { Run(*a); });
}

}  // namespace optikin::tools

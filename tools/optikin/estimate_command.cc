// `optikin estimate LOG --out DIR`: the rover's joint state, frame by frame, with its covariance
// (docs/estimation.md).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "commands.h"
#include "optikin/core/error.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/io/camera_io.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/states_io.h"
#include "optikin/replay/metrics.h"
#include "optikin/replay/runner.h"

namespace optikin::tools {
namespace {

namespace fs = std::filesystem;

struct EstimateArgs {
  BagArgs bag;
  std::string log, out, method = "joint", rover, camera, measurements;
  bool write_measurements = false;
  int flow_tracks = estimate::JointOptions().max_flow_tracks_per_wheel;
  std::vector<std::string> use = {"tags", "colour", "correction", "flow"};
  SmoothArgs smooth;
};

// `optikin estimate` on a synthetic log: each method against the truth, printed and written to
// DIR/truth_summary.json (the metrics.json schema of `optikin replay`, docs/replay.md).
void SummariseAgainstTruth(const io::Log& log, const kinematics::RoverModel& rover,
                           const std::vector<replay::MethodOutput>& outputs,
                           const replay::RunResult& run, const std::string& path) {
  replay::Report report =
      replay::NewReport(log, run, "truth/data.csv", replay::DescribeJoints(rover));
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    const io::StatesTable states = io::ReadStates(outputs[k].states_path);
    const auto truth = replay::AlignReference(*log.truth, report.joints, states.timestamps_ns);
    replay::MethodMetrics m = replay::Compare(outputs[k].method, states, truth, {}, report.joints,
                                              run.methods[k].ms_per_frame);
    m.errors.clear();
    report.methods.push_back(std::move(m));
  }
  replay::WriteMetricsJson(path, report);
  std::printf("\nagainst the truth (%s):\n%s", path.c_str(),
              replay::FormatJointTable(report, report.methods).c_str());
}

void Run(const EstimateArgs& a) {
  const io::Log log = ReadLogWarning(a.log, a.bag);
  const io::RoverSetup setup = LoadRoverSetup(log, a.rover, a.camera);
  fs::create_directories(a.out);
  // A second run into the same folder replaces the first one's results whole (a run of `both`
  // before one of `joint` would leave a stale states_sequential.csv beside the new states.csv).
  // Only the files an estimate writes are removed.
  std::error_code ec;
  for (const char* f : {"states", "states_sequential", "covariance", "covariance_sequential"})
    for (const char* ext : {".csv", ".jsonl"})
      for (const char* partial : {"", ".partial"}) fs::remove(a.out + "/" + f + ext + partial, ec);
  for (const char* f : {"measurements.jsonl", "measurements.jsonl.partial", "truth_summary.json",
                        "truth_summary.json.partial"})
    fs::remove(a.out + "/" + f, ec);

  replay::RunOptions o;
  auto add = [&](const std::string& name, const std::string& suffix) {
    o.methods.push_back(
        {name, a.out + "/states" + suffix + ".csv", a.out + "/covariance" + suffix + ".jsonl"});
  };
  const std::vector<std::string> methods =
      MethodsFor(setup.rover, a.method == "both" ? std::vector<std::string>{"joint", "sequential"}
                                                 : std::vector<std::string>{a.method});
  for (const std::string& m : methods)
    add(m, m == "sequential" && methods.size() > 1 ? "_sequential" : "");
  o.joint.max_flow_tracks_per_wheel = a.flow_tracks;
  auto uses = [&](const char* what) {
    return std::find(a.use.begin(), a.use.end(), what) != a.use.end();
  };
  o.joint.use_tags = uses("tags");
  o.joint.use_colour = uses("colour");
  o.joint.use_correction = uses("correction");
  o.joint.use_flow = uses("flow");
  o.measurements_file = a.measurements;
  o.smooth = a.smooth.states;
  o.smooth_lag = a.smooth.lag;
  // The tags on a second thread when there is a second core (the same results).
  o.measure.threads = std::thread::hardware_concurrency() > 1 ? 2 : 1;
  if (a.write_measurements && a.measurements.empty())
    o.measurements_out = a.out + "/measurements.jsonl";
  const bool tty = isatty(STDERR_FILENO);
  o.progress = [tty](std::size_t done, std::size_t total) {
    if (tty || done == total || done % 100 == 1) {
      std::fprintf(stderr, "%sestimate %zu/%zu frames", tty ? "\r" : "", done, total);
      if (!tty || done == total) std::fprintf(stderr, "\n");
    }
  };
  o.skipped = [tty](TimestampNs t, const std::string& why) {
    std::fprintf(stderr, "%sskipped frame %lld: %s\n", tty ? "\n" : "", (long long)t, why.c_str());
  };
  const replay::RunResult run = replay::RunLog(log, setup, o);
  std::printf("%zu frames (%d skipped", run.frames, run.skipped);
  if (!a.measurements.empty()) std::printf(", %d measurement lines for no frame", run.unmatched);
  std::printf(")\nwrote %s/states*.csv and covariance*.jsonl\n", a.out.c_str());
  for (const replay::MethodRun& m : run.methods)
    std::printf("%s: estimate median %.3f ms per frame\n", m.method.c_str(),
                replay::Median(m.estimate_ms));
  if (log.truth)
    SummariseAgainstTruth(log, setup.rover, o.methods, run, a.out + "/truth_summary.json");
}

}  // namespace

void RegisterEstimateCommand(CLI::App& app) {
  auto a = std::make_shared<EstimateArgs>();
  CLI::App* c = app.add_subcommand("estimate", "The rover's joint state in every frame of a log");
  c->add_option("log", a->log, "Log folder or bag (.bag, .mcap, .db3)")->required();
  AddBagOptions(c, &a->bag);
  c->add_option("--out", a->out, "Output folder (states.csv, covariance.jsonl)")->required();
  c->add_option("--method", a->method,
                "joint (one problem per frame), sequential (the poster's method) or both "
                "(states.csv and states_sequential.csv from the same measurements)")
      ->check(CLI::IsMember({"joint", "sequential", "both"}));
  c->add_option("--rover", a->rover, "Rover file (default: the log's rover.yaml)");
  c->add_option("--camera", a->camera, "Camera file (default: the log's camera.yaml)");
  c->add_option("--measurements", a->measurements,
                "Use a measurements.jsonl from `optikin measure` instead of the images");
  c->add_option("--flow-tracks", a->flow_tracks,
                "Joint method: flow tracks used per wheel and frame (0: all measured)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--use", a->use,
                "Joint method: the measurement types to use (default all: tags colour correction "
                "flow)")
      ->check(CLI::IsMember({"tags", "colour", "correction", "flow"}))
      ->delimiter(',');
  AddSmoothOptions(c, &a->smooth);
  c->add_flag("--write-measurements", a->write_measurements,
              "Also write what the detectors saw to DIR/measurements.jsonl (for --measurements)");
  c->callback([a] { Run(*a); });
}

}  // namespace optikin::tools

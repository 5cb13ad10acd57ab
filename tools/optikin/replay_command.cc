// `optikin replay LOG --out DIR`: runs the estimators over a log and compares them with the
// rover's own sensors: the poster's table, metrics.json, per-frame errors and plots
// (docs/replay.md).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include "commands.h"
#include "optikin/bag/bag.h"
#include "optikin/bag/bag_log.h"
#include "optikin/core/error.h"
#include "optikin/estimate/sequential_estimator.h"
#include "optikin/io/camera_io.h"
#include "optikin/io/files.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/states_io.h"
#include "optikin/replay/metrics.h"
#include "optikin/replay/runner.h"

namespace optikin::tools {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};

extern "C" void OnSigint(int) {
  g_stop.store(true);
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the program at once
}

// A one-line progress bar on a terminal; a line every 10% otherwise (logs, CI).
class ReplayProgress {
 public:
  explicit ReplayProgress(std::string what) : what_(std::move(what)), tty_(isatty(STDERR_FILENO)) {}
  void operator()(std::size_t done, std::size_t total) {
    const double s = std::chrono::duration<double>(Clock::now() - start_).count();
    const double fps = s > 0 ? double(done) / s : 0;
    if (tty_) {
      const auto now = Clock::now();
      if (done != total && now - last_ < std::chrono::milliseconds(100)) return;
      last_ = now;
      const int width = 30;
      const int filled = total ? int(width * done / total) : width;
      const double eta = fps > 0 ? double(total - done) / fps : 0;
      std::fprintf(stderr, "\r%s [%s%s] %zu/%zu frames, %.0f frames/s, %.0f s left ", what_.c_str(),
                   std::string(std::size_t(filled), '#').c_str(),
                   std::string(std::size_t(width - filled), '.').c_str(), done, total, fps, eta);
      if (done == total) std::fprintf(stderr, "\n");
    } else {
      const std::size_t step = std::max<std::size_t>(1, total / 10);
      if (done % step == 0 || done == total)
        std::fprintf(stderr, "%s %zu/%zu frames, %.0f frames/s\n", what_.c_str(), done, total, fps);
    }
  }
  void Interrupted() {
    if (tty_) std::fprintf(stderr, "\n");
  }

 private:
  std::string what_;
  bool tty_;
  Clock::time_point start_ = Clock::now(), last_{};
};

std::string ExecutableDir() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : p.parent_path().string();
}

// The plotting script: $OPTIKIN_PLOT_SCRIPT, the installed copy beside the program
// (<prefix>/share/optikin/), or the source tree's.
std::string FindPlotScript() {
  if (const char* env = std::getenv("OPTIKIN_PLOT_SCRIPT")) return env;
  const std::string exe = ExecutableDir();
  for (const std::string& p : {exe + "/../share/optikin/plot_replay.py",
                               std::string(OPTIKIN_SOURCE_DIR) + "/tools/plot_replay.py"})
    if (!exe.empty() && fs::exists(p)) return p;
  return {};
}

// Debian's Python, which has python3-matplotlib (tools/install-deps.sh); $OPTIKIN_PYTHON wins.
std::string FindPython() {
  if (const char* env = std::getenv("OPTIKIN_PYTHON")) return env;
  if (fs::exists("/usr/bin/python3")) return "/usr/bin/python3";
  return "python3";
}

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs the plotting script; returns an empty string or why there are no plots.
std::string Plot(const std::string& dir) {
  const std::string script = FindPlotScript();
  if (script.empty()) return "plot_replay.py not found (set OPTIKIN_PLOT_SCRIPT)";
  const std::string log = dir + "/plots/plot.log";
  fs::create_directories(dir + "/plots");
  const std::string cmd =
      Quote(FindPython()) + " " + Quote(script) + " " + Quote(dir) + " >" + Quote(log) + " 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::ifstream f(log);
    std::string line, last;
    while (std::getline(f, line))
      if (!line.empty()) last = line;
    return "the plotting script failed (" + last + "; see " + log + ")";
  }
  fs::remove(log);
  return {};
}

// Every file a replay writes into `dir`, and then its sub-folders if that left them empty.
void RemoveReplayOutputs(const std::string& dir) {
  std::error_code ec;
  for (const char* f : {"metrics.json", "table.txt", "metrics.json.partial"})
    fs::remove(dir + "/" + f, ec);
  if (fs::is_directory(dir + "/plots", ec)) {
    for (const auto& e : fs::directory_iterator(dir + "/plots", ec)) {
      const std::string ext = e.path().extension().string();
      if (ext == ".png" || e.path().filename() == "plot.log") fs::remove(e.path(), ec);
    }
    if (fs::is_empty(dir + "/plots", ec)) fs::remove(dir + "/plots", ec);
  }
  for (const char* m : {"joint", "sequential"}) {
    const std::string sub = dir + "/" + m;
    if (!fs::is_directory(sub, ec)) continue;
    for (const char* f :
         {"states.csv", "covariance.jsonl", "errors.csv", "errors_truth.csv", "states.csv.partial",
          "covariance.jsonl.partial", "errors.csv.partial", "errors_truth.csv.partial"})
      fs::remove(sub + "/" + f, ec);
    if (fs::is_empty(sub, ec)) fs::remove(sub, ec);
  }
}

std::string Ms(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

// "3 frame(s) could not be read or measured (2 missing, 1 unreadable)".
std::string SkippedSummary(const std::vector<replay::SkippedFrame>& skipped) {
  int missing = 0, unreadable = 0, size = 0;
  for (const replay::SkippedFrame& f : skipped) {
    if (f.reason.find("missing (no such image file)") != std::string::npos)
      ++missing;
    else if (f.reason.find("cannot read the image") != std::string::npos)
      ++unreadable;
    else if (f.reason.find("expected the camera's") != std::string::npos)
      ++size;
  }
  const int other = int(skipped.size()) - missing - unreadable - size;
  std::string s = std::to_string(skipped.size()) + " frame(s) could not be read or measured (";
  std::string parts;
  auto add = [&](int n, const char* what) {
    if (n) parts += (parts.empty() ? "" : ", ") + std::to_string(n) + " " + what;
  };
  add(missing, "missing");
  add(unreadable, "unreadable");
  add(size, "of the wrong size");
  add(other, "other");
  return s + parts + "; listed in metrics.json)";
}

}  // namespace

ReplaySummary Replay(const ReplayRequest& r) {
  const io::Log log = ReadLogWarning(r.log, r.bag);
  if (!log.reference && !log.truth)
    throw InputError(r.log + "/reference/data.csv", "",
                     "missing: replay compares with the rover's own sensors (`optikin estimate` "
                     "estimates without them)");
  const io::RoverSetup setup = LoadRoverSetup(log, r.rover, r.camera);
  const std::vector<replay::JointInfo> joints = replay::DescribeJoints(setup.rover);

  // A second run into the same folder replaces the first one's results whole. Only the files
  // a replay writes are removed (the folder may hold a user's own files too).
  fs::create_directories(r.out);
  RemoveReplayOutputs(r.out);

  replay::RunOptions o;
  const std::vector<std::string> methods = MethodsFor(setup.rover, r.methods);
  for (const std::string& m : methods) {
    fs::create_directories(r.out + "/" + m);
    o.methods.push_back(
        {m, r.out + "/" + m + "/states.csv", r.out + "/" + m + "/covariance.jsonl"});
  }
  o.measurements_file = r.measurements;
  o.smooth = r.smooth.states;
  o.smooth_lag = r.smooth.lag;
  // The tags on a second thread when there is a second core (the same results).
  o.measure.threads = std::thread::hardware_concurrency() > 1 ? 2 : 1;
  ReplayProgress progress("replay");
  o.progress = [&progress](std::size_t d, std::size_t n) { progress(d, n); };
  o.skipped = [](TimestampNs t, const std::string& why) {
    std::fprintf(stderr, "\nskipped frame %lld: %s\n", (long long)t, why.c_str());
  };
  g_stop.store(false);
  o.stop = &g_stop;
  const auto old_handler = std::signal(SIGINT, OnSigint);
  replay::RunResult run;
  try {
    run = replay::RunLog(log, setup, o);
  } catch (...) {
    std::signal(SIGINT, old_handler);
    throw;
  }
  std::signal(SIGINT, old_handler);
  if (run.interrupted) {
    progress.Interrupted();
    std::fprintf(stderr, "interrupted: %zu of %zu frames processed; writing what was computed\n",
                 run.processed, run.frames);
  }

  replay::Report report =
      replay::NewReport(log, run, log.reference ? "reference/data.csv" : "truth/data.csv", joints);
  for (const replay::JointInfo& j : joints) {
    const auto it = log.reference_sigma.find(j.name);
    report.reference_sigma.push_back(log.reference && it != log.reference_sigma.end() ? it->second
                                                                                      : 0.0);
  }
  for (std::size_t k = 0; k < methods.size(); ++k) {
    const std::string dir = r.out + "/" + methods[k];
    const io::StatesTable states = io::ReadStates(dir + "/states.csv");
    const auto ref = replay::AlignReference(log.reference ? *log.reference : *log.truth, joints,
                                            states.timestamps_ns);
    replay::MethodMetrics m = replay::Compare(methods[k], states, ref, report.reference_sigma,
                                              joints, run.methods[k].ms_per_frame);
    replay::WriteErrors(dir + "/errors.csv", states.timestamps_ns, joints, ref, m.errors);
    m.errors.clear();
    report.methods.push_back(std::move(m));
    if (log.truth && log.reference) {
      const auto truth = replay::AlignReference(*log.truth, joints, states.timestamps_ns);
      replay::MethodMetrics mt =
          replay::Compare(methods[k], states, truth, {}, joints, run.methods[k].ms_per_frame);
      replay::WriteErrors(dir + "/errors_truth.csv", states.timestamps_ns, joints, truth,
                          mt.errors);
      mt.errors.clear();
      report.against_truth.push_back(std::move(mt));
    }
  }
  replay::WriteMetricsJson(r.out + "/metrics.json", report);

  std::ostringstream text;
  fs::path log_path = fs::path(r.log).lexically_normal();
  if (log_path.filename().empty()) log_path = log_path.parent_path();  // "LOG/"
  const std::string name = log_path.filename().string();
  text << replay::FormatPosterTable(report, report.methods,
                                    "Log " + name + ": against " + r.log + "/" + report.reference +
                                        (run.interrupted ? " (INTERRUPTED: partial)" : ""));
  text << "\n" << replay::FormatJointTable(report, report.methods);
  if (!report.against_truth.empty()) {
    text << "\n"
         << replay::FormatPosterTable(
                report, report.against_truth,
                "Against the truth (synthetic log: " + r.log + "/truth/data.csv)");
    text << "\n" << replay::FormatJointTable(report, report.against_truth);
  }
  text << "\nper frame (median): reading the image " << Ms(replay::Median(run.read_ms))
       << " ms, measuring " << Ms(replay::Median(run.measure_ms)) << " ms";
  for (const replay::MethodRun& m : run.methods)
    text << ", " << m.method << " estimate " << Ms(replay::Median(m.estimate_ms)) << " ms";
  text << "\n";
  if (run.skipped) text << "\n" << SkippedSummary(run.skipped_frames) << "\n";
  io::WriteFileWhole(r.out + "/table.txt", text.str());
  std::fputs(text.str().c_str(), stdout);

  ReplaySummary s;
  s.interrupted = run.interrupted;
  if (r.plots) {
    s.plot_error = Plot(r.out);
    if (s.plot_error.empty())
      std::printf("\nplots: %s/plots/ (summary.png, <joint>.png, error_histograms.png)\n",
                  r.out.c_str());
    else
      std::fprintf(stderr, "\nno plots: %s\n", s.plot_error.c_str());
  }
  std::printf("metrics: %s/metrics.json; per-frame states and errors: %s/<method>/\n",
              r.out.c_str(), r.out.c_str());
  std::fflush(stdout);
  return s;
}

namespace {

struct ReplayArgs {
  ReplayRequest request;
  std::vector<std::string> methods = {"joint", "sequential"};
};

}  // namespace

void RegisterReplayCommand(CLI::App& app) {
  auto a = std::make_shared<ReplayArgs>();
  CLI::App* c = app.add_subcommand(
      "replay", "Replay a log with each method and compare with the rover's own sensors");
  c->add_option("log", a->request.log, "Log folder or bag (.bag, .mcap, .db3)")->required();
  AddBagOptions(c, &a->request.bag);
  c->add_option("--out", a->request.out, "Output folder (metrics.json, plots/, <method>/)")
      ->required();
  c->add_option("--methods", a->methods, "Methods to run, comma-separated: joint,sequential")
      ->check(CLI::IsMember({"joint", "sequential"}))
      ->delimiter(',')
      ->capture_default_str();
  c->add_option("--rover", a->request.rover, "Rover file (default: the log's rover.yaml)");
  c->add_option("--camera", a->request.camera, "Camera file (default: the log's camera.yaml)");
  c->add_option("--measurements", a->request.measurements,
                "Use a measurements.jsonl from `optikin measure` instead of the images");
  AddSmoothOptions(c, &a->request.smooth);
  c->add_flag(
      "--no-plots", [a](std::int64_t) { a->request.plots = false; }, "Do not draw the plots");
  c->callback([a] {
    a->request.methods.clear();
    for (const std::string& m : a->methods)
      if (std::find(a->request.methods.begin(), a->request.methods.end(), m) ==
          a->request.methods.end())
        a->request.methods.push_back(m);
    const ReplaySummary s = Replay(a->request);
    if (s.interrupted) throw Interrupted();
  });
}

void AddBagOptions(CLI::App* c, BagArgs* a) {
  c->add_option("--image-topic", a->image_topic,
                "Bag: the camera's topic (sensor_msgs/Image or CompressedImage; needed when the "
                "bag has several)");
  c->add_option("--camera-info-topic", a->camera_info_topic,
                "Bag: the CameraInfo topic that gives the camera (default: the bag's one, if any; "
                "--camera overrides it)");
  c->add_option("--joint-states-topic", a->joint_states_topic,
                "Bag: the JointState topic of the rover's own sensors, the reference (default: "
                "the bag's one, if any)");
  c->add_option("--reference-map", a->reference_map,
                "Bag: a YAML file mapping JointState names to the rover's states, with scale and "
                "offset (docs/log-format.md)")
      ->check(CLI::ExistingFile);
  c->add_option("--stamp", a->stamp,
                "Bag: stamp frames and readings by their header (header) or by the recorder's "
                "receive time (receive)")
      ->check(CLI::IsMember({"header", "receive"}))
      ->capture_default_str();
}

io::Log ReadLogWarning(const std::string& dir, const BagArgs& bag) {
  io::Log log;
  if (bag::IsBag(dir)) {
    bag::BagLogOptions o;
    o.image_topic = bag.image_topic;
    o.camera_info_topic = bag.camera_info_topic;
    o.joint_states_topic = bag.joint_states_topic;
    o.reference_map = bag.reference_map;
    o.receive_time = bag.stamp == "receive";
    log = bag::ReadBagLog(dir, o);
  } else {
    log = io::ReadLog(dir);
  }
  for (const std::string& w : log.warnings)
    std::fprintf(stderr, "optikin: warning: %s\n", w.c_str());
  return log;
}

void AddSmoothOptions(CLI::App* c, SmoothArgs* a) {
  c->add_option("--smooth", a->states,
                "Joint method: smooth these states back over later frames (none, wheels, all; "
                "docs/estimation.md)")
      ->check(CLI::IsMember({"none", "wheels", "all"}))
      ->capture_default_str();
  c->add_option("--smooth-lag", a->lag,
                "Smoothing: a frame's estimate uses at least this many later frames")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

std::vector<std::string> MethodsFor(const kinematics::RoverModel& rover,
                                    const std::vector<std::string>& methods) {
  if (std::find(methods.begin(), methods.end(), "sequential") == methods.end() ||
      methods.size() < 2)
    return methods;
  try {
    estimate::SequentialEstimator check(rover);
  } catch (const UnsupportedError& e) {
    std::fprintf(stderr, "optikin: warning: %s: running without the sequential method\n", e.what());
    std::vector<std::string> out;
    for (const std::string& m : methods)
      if (m != "sequential") out.push_back(m);
    return out;
  }
  return methods;
}

io::RoverSetup LoadRoverSetup(const io::Log& log, const std::string& rover_file,
                              const std::string& camera_file, bool resolve_response) {
  const std::string rover = !rover_file.empty() ? rover_file : log.rover_file;
  if (rover.empty())
    throw UsageError(
        log.dir + (log.is_bag() ? " is a bag, which holds no rover file" : " has no rover.yaml") +
        ": give the rover with --rover");
  io::RoverSetup setup = io::ReadRoverSetup(rover);
  std::string used = setup.rover.camera_file;
  if (!camera_file.empty())
    setup.camera = io::ReadCamera(used = camera_file);
  else if (!log.camera_file.empty())
    setup.camera = io::ReadCamera(used = log.camera_file);
  else if (!log.camera_text.empty()) {
    io::CameraReadOptions ros;
    ros.format = io::CameraFormat::kRos;
    setup.camera = io::ReadCameraFromString(log.camera_text, used = log.camera_text_source, ros);
  }
  if (resolve_response) ResolveResponse(log, used, &setup);
  return setup;
}

}  // namespace optikin::tools

// `optikin calibrate LOG --out FILE`: estimates the camera-to-mount pose and the joints' zero
// offsets from a calibration drive, writes the calibrated rover file and a report
// (docs/calibration.md).
#include <stdlib.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "commands.h"
#include "optikin/calibrate/calibrator.h"
#include "optikin/core/error.h"
#include "optikin/io/files.h"
#include "optikin/io/log.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/states_io.h"
#include "optikin/measure/measurer.h"
#include "optikin/replay/runner.h"

namespace optikin::tools {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Reference sensor noise assumed when the log does not state it (reference/sensors.yaml).
constexpr double kDefaultAngleSigma = DegToRad(0.2);
constexpr double kDefaultLengthSigma = 0.0005;

struct CalibrateArgs {
  BagArgs bag;
  std::string log, out, rover, camera, measurements, save_measurements;
  int frames = 600;
  double tag_corner_fixed_sigma = calibrate::CalibrationOptions().tag_corner_bias_sigma;
  std::vector<std::string> offsets, hold;
  bool offsets_given = false, no_offsets = false, no_camera = false;
};

// A temporary folder, removed with everything in it when this goes out of scope.
class TempDir {
 public:
  TempDir() {
    std::string t = (fs::temp_directory_path() / "optikin-calibrate-XXXXXX").string();
    if (!mkdtemp(t.data())) throw IoError("cannot create a temporary folder in " + t);
    path_ = t;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// The truth's value of each parameter (synthetic logs): the same quantities as the report's.
std::map<std::string, double> TruthValues(const kinematics::RoverModel& nominal,
                                          const kinematics::RoverModel& truth) {
  std::map<std::string, double> v;
  const Vec3d w = kinematics::AngleAxisFromRotation(truth.cam_from_mount.R *
                                                    nominal.cam_from_mount.R.transpose());
  const char* axes = "xyz";
  for (int i = 0; i < 3; ++i) {
    v[std::string("camera.rotation_") + axes[i]] = w[i];
    v[std::string("camera.translation_") + axes[i]] = truth.cam_from_mount.t[i];
  }
  for (const kinematics::Joint& j : truth.joints)
    if (truth.StateIndex(j.name) >= 0) v[j.name] = j.zero_offset;
  return v;
}

// The frames of `sub`, measured (or read from --measurements) and bound to the rover; each
// frame's start state where one is known (NaN: start at the reference).
std::vector<calibrate::CalibrationFrame> MeasureFrames(const CalibrateArgs& a, const io::Log& log,
                                                       const io::Log& sub,
                                                       const io::RoverSetup& setup) {
  const kinematics::RoverModel& rover = setup.rover;
  const int n = rover.num_states();
  std::vector<calibrate::CalibrationFrame> frames;
  auto add = [&](measure::FrameMeasurements fm, const std::vector<double>* start) {
    measure::BindToModel(rover, &fm);
    calibrate::CalibrationFrame f;
    f.measurements = std::move(fm);
    f.start = Eigen::VectorXd::Constant(n, NAN);
    if (start)
      for (int s = 0; s < n && s < int(start->size()); ++s) f.start[s] = (*start)[std::size_t(s)];
    frames.push_back(std::move(f));
  };
  if (!a.measurements.empty()) {
    std::map<TimestampNs, bool> wanted;
    for (const io::CameraFrame& f : sub.frames) wanted[f.timestamp_ns] = true;
    io::MeasurementsReader reader(a.measurements);
    measure::FrameMeasurements fm;
    while (reader.Next(&fm)) {
      if (wanted.count(fm.timestamp_ns)) add(std::move(fm), nullptr);
      fm = {};
    }
    return frames;
  }
  // The nominal model may be off by degrees and centimetres: wider windows around its
  // prediction. The wheels are not calibrated: no flow, no correction markers.
  measure::MeasureOptions mo;
  mo.tag.view_margin = 1.0;
  mo.tag.gate_px = 60;
  mo.colour_marker.gate_px = 40;
  mo.flow = false;
  mo.correction = false;
  std::unique_ptr<io::MeasurementsWriter> save;
  if (!a.save_measurements.empty())
    save = std::make_unique<io::MeasurementsWriter>(a.save_measurements);
  const std::size_t total = sub.frames.size();
  if (!log.reference) {
    TempDir work;
    replay::RunOptions ro;
    ro.methods.push_back({"joint", work.path() + "/states.csv", ""});
    ro.measure = mo;
    ro.measurements_out = work.path() + "/measurements.jsonl";
    ro.progress = [](std::size_t d, std::size_t of) {
      if (d % std::max<std::size_t>(1, of / 10) == 0 || d == of)
        std::fprintf(stderr, "measuring %zu/%zu frames\n", d, of);
    };
    replay::RunLog(sub, setup, ro);
    const io::StatesTable states = io::ReadStates(work.path() + "/states.csv");
    io::MeasurementsReader reader(work.path() + "/measurements.jsonl");
    measure::FrameMeasurements fm;
    for (std::size_t r = 0; reader.Next(&fm); ++r) {
      if (save) save->Append(fm);
      const std::vector<double>* start =
          r < states.values.size() && states.timestamps_ns[r] == fm.timestamp_ns ? &states.values[r]
                                                                                 : nullptr;
      add(std::move(fm), start);
      fm = {};
    }
    if (save) save->Close();
    return frames;
  }
  std::vector<measure::FrameMeasurements> measured(total);
  std::vector<std::string> failed(total);
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex print;
  auto work = [&] {
    measure::Measurer measurer(rover, setup.camera, mo);
    for (std::size_t i = next++; i < total; i = next++) {
      const TimestampNs t = sub.frames[i].timestamp_ns;
      try {
        const Image im = sub.ReadFrame(i);
        std::vector<double> q = io::InterpolateJoints(*log.reference, rover.state_names, t);
        for (double& v : q)
          if (std::isnan(v)) v = 0;  // a joint the rover does not read: its zero
        measurer.Reset();
        measure::FrameMeasurements fm = measurer.Measure(im, t, q.data());
        const auto is_tag = [](const measure::Measurement& m) {
          return m.type == measure::MeasurementType::kTagCorner;
        };
        // No tag where the reading puts it: look for them in the whole image.
        if (std::none_of(fm.measurements.begin(), fm.measurements.end(), is_tag))
          fm = measurer.Measure(im, t, q.data(), true);
        measured[i] = std::move(fm);
      } catch (const Error& e) {
        failed[i] = e.what();
      }
      const std::size_t d = ++done;
      if (d % std::max<std::size_t>(1, total / 10) == 0 || d == total) {
        std::lock_guard<std::mutex> lock(print);
        std::fprintf(stderr, "measuring %zu/%zu frames\n", d, total);
      }
    }
  };
  std::vector<std::thread> pool;
  const unsigned threads = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
  for (unsigned k = 1; k < threads; ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  for (std::size_t i = 0; i < total; ++i) {
    if (!failed[i].empty()) {
      std::fprintf(stderr, "skipped frame %lld: %s\n", (long long)sub.frames[i].timestamp_ns,
                   failed[i].c_str());
      continue;
    }
    if (save) save->Append(measured[i]);
    add(std::move(measured[i]), nullptr);
  }
  if (save) save->Close();
  return frames;
}

void RunCalibrate(const CalibrateArgs& a) {
  io::Log log = ReadLogWarning(a.log, a.bag);
  const io::RoverSetup setup = LoadRoverSetup(log, a.rover, a.camera);
  const kinematics::RoverModel& rover = setup.rover;
  if (a.frames < 1) throw UsageError("--frames must be at least 1");
  const fs::path out_dir = fs::absolute(a.out).parent_path();
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir))
    throw IoError("--out " + a.out + ": cannot create the folder " + out_dir.string());

  calibrate::CalibrationOptions co;
  co.source = a.log;
  co.camera = !a.no_camera;
  if (a.no_offsets)
    co.offsets = std::vector<std::string>{};
  else if (a.offsets_given)
    co.offsets = a.offsets;
  co.hold = a.hold;
  co.tag_corner_bias_sigma = a.tag_corner_fixed_sigma;
  calibrate::CheckOptions(rover, co);

  // The frames used: at most --frames, spread evenly over the log.
  const std::size_t total = log.frames.size();
  const std::size_t step =
      std::max<std::size_t>(1, (total + std::size_t(a.frames) - 1) / std::size_t(a.frames));
  io::Log sub = log;
  sub.frames.clear();
  for (std::size_t i = 0; i < total; i += step) sub.frames.push_back(log.frames[i]);

  // Measure them. With the rover's own readings, each frame is measured around the reading
  // (frames are independent then: measured on every core); without, the joint estimator with
  // the nominal model tracks the rover from frame to frame.
  std::fprintf(stderr, "calibrate: %zu of the log's %zu frames (every %zu)\n", sub.frames.size(),
               total, step);
  std::vector<calibrate::CalibrationFrame> frames = MeasureFrames(a, log, sub, setup);
  std::vector<std::string> assumed;
  if (log.reference) {
    std::vector<double> sigma;
    for (std::size_t s = 0; s < rover.state_names.size(); ++s) {
      const std::string& name = rover.state_names[s];
      const auto it = log.reference_sigma.find(name);
      if (it != log.reference_sigma.end()) {
        sigma.push_back(it->second);
      } else {
        const int j = rover.JointIndex(name);
        const bool angle = rover.joints[std::size_t(j)].type == kinematics::JointType::kRevolute;
        sigma.push_back(angle ? kDefaultAngleSigma : kDefaultLengthSigma);
        assumed.push_back(name);
      }
    }
    std::vector<TimestampNs> t;
    for (const auto& f : frames) t.push_back(f.measurements.timestamp_ns);
    std::vector<TimestampNs> gaps;
    for (std::size_t i = 1; i < t.size(); ++i) gaps.push_back(t[i] - t[i - 1]);
    std::sort(gaps.begin(), gaps.end());
    const TimestampNs half =
        std::min<TimestampNs>(100'000'000, gaps.empty() ? 100'000'000 : gaps[gaps.size() / 2] / 2);
    std::vector<Eigen::VectorXd> value, sd;
    calibrate::ReferenceAtFrames(*log.reference, rover.state_names, sigma, t, half, &value, &sd);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      frames[i].reference = value[i];
      frames[i].reference_sigma = sd[i];
    }
  } else {
    std::fprintf(stderr,
                 "note: %s has no reference (reference/data.csv, or a bag's JointState): the "
                 "zero offsets cannot be told from the "
                 "joint states and are held\n",
                 a.log.c_str());
  }
  if (!assumed.empty() && log.reference)
    std::fprintf(
        stderr, "note: %s does not give the noise of %s; assuming %.2f deg / %.1f mm\n",
        (log.is_bag() ? a.log + " (a bag)" : a.log + "/reference/sensors.yaml").c_str(),
        [&] {
          std::string s;
          for (const auto& n : assumed) s += (s.empty() ? "" : ", ") + n;
          return s;
        }()
            .c_str(),
        RadToDeg(kDefaultAngleSigma), kDefaultLengthSigma * 1e3);

  const calibrate::CalibrationResult res = calibrate::Calibrate(rover, frames, co);

  // The calibrated rover file, naming the camera it was calibrated with.
  std::string camera_used = !a.camera.empty()
                                ? a.camera
                                : (!log.camera_file.empty() ? log.camera_file : rover.camera_file);
  if (a.camera.empty() && log.camera_file.empty() && !log.camera_text.empty()) {
    // A bag's CameraInfo: written beside the rover file, which names it.
    camera_used = a.out + ".camera.yaml";
    io::WriteFileWhole(camera_used, log.camera_text);
  }
  const std::string camera_rel =
      fs::relative(fs::absolute(camera_used), out_dir).lexically_normal().string();
  {
    // The rover file, saying where it came from; written whole or not at all.
    std::string text = "# Calibrated by `optikin calibrate` from " + a.log + " (" +
                       std::to_string(res.frames_used) +
                       " frames); report: " + fs::path(a.out).filename().string() +
                       ".report.txt\n" + io::WriteRoverToString(res.rover, camera_rel);
    // An earlier run's report must not sit beside this run's rover file, even for a moment.
    fs::remove(a.out + ".report.json", ec);
    fs::remove(a.out + ".report.txt", ec);
    io::WriteFileWhole(a.out, text);
  }

  // The report.
  std::string text = calibrate::FormatReport(res);
  json j;
  j["log"] = a.log;
  j["rover_in"] = !a.rover.empty() ? a.rover : log.rover_file;
  j["rover_out"] = a.out;
  j["camera"] = camera_used;
  j["frames"] = res.frames;
  j["frames_in_log"] = total;
  j["frames_used"] = res.frames_used;
  j["bearings"] = res.points;
  j["reference_readings"] = res.reference_priors;
  j["outliers"] = res.outliers;
  j["residual_rms_whitened"] = {{"before", res.rms_before}, {"after", res.rms_after}};
  j["residual_rms_rad"] = {{"before", res.rms_angle_before}, {"after", res.rms_angle_after}};
  j["variance_factor"] = res.variance_factor;
  j["iterations"] = res.iterations;
  j["converged"] = res.converged;
  j["solve_seconds"] = res.seconds;
  json params = json::array(), held = json::array();
  std::map<std::string, double> truth;
  const std::string truth_file = a.log + "/truth/rover.yaml";
  if (fs::exists(truth_file)) truth = TruthValues(rover, io::ReadRover(truth_file));
  std::string truth_text;
  for (std::size_t i = 0; i < res.parameters.size(); ++i) {
    const calibrate::Parameter& p = res.parameters[i];
    json q = {{"name", p.name},
              {"unit", p.unit},
              {"before", p.before},
              {"after", p.after},
              {"sigma", p.sigma},
              {"sigma_fixed", p.sigma_fixed},
              {"prior_sigma", p.prior_sigma},
              {"estimated", p.estimated},
              {"held_because", p.held_because}};
    const auto t = truth.find(p.name);
    if (t != truth.end()) {
      q["truth"] = t->second;
      q["error"] = p.after - t->second;
      q["error_sigmas"] =
          p.sigma > 0 ? NumberOrNull((p.after - t->second) / p.sigma) : json(nullptr);
      const bool angle = p.unit == "rad";
      char line[160];
      std::snprintf(
          line, sizeof line, "%-26s %12.4f %12.4f %10s\n",
          (p.name + (angle ? " [deg]" : " [mm]")).c_str(),
          angle ? RadToDeg(t->second) : t->second * 1e3,
          angle ? RadToDeg(p.after - t->second) : (p.after - t->second) * 1e3,
          p.sigma > 0 ? std::to_string((p.after - t->second) / p.sigma).substr(0, 6).c_str() : "-");
      truth_text += line;
    }
    params.push_back(q);
    if (!p.estimated) held.push_back({{"name", p.name}, {"because", p.held_because}});
  }
  j["parameters"] = params;
  j["held"] = held;
  json weak = json::array();
  for (const calibrate::WeakDirection& w : res.weak_directions) {
    json c = json::object();
    for (const auto& [name, v] : w.components) c[name] = v;
    weak.push_back({{"held", w.held}, {"information", w.information}, {"components", c}});
  }
  j["unobservable"] = weak;
  json names = json::array(), cov = json::array();
  for (const auto& p : res.parameters) names.push_back(p.name);
  for (Eigen::Index r = 0; r < res.covariance.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < res.covariance.cols(); ++c) row.push_back(res.covariance(r, c));
    cov.push_back(row);
  }
  j["covariance"] = {{"parameters", names}, {"matrix", cov}};
  if (!truth_text.empty()) {
    char head[160];
    std::snprintf(head, sizeof head, "\nAgainst the truth (%s):\n%-26s %12s %12s %10s\n",
                  truth_file.c_str(), "parameter", "truth", "error", "error/sigma");
    text += head + truth_text;
    // The camera's rotation error as one angle, and its translation error as one length.
    const kinematics::RoverModel t = io::ReadRover(truth_file);
    const double rot =
        Eigen::AngleAxisd(res.rover.cam_from_mount.R * t.cam_from_mount.R.transpose()).angle();
    const double trans = (res.rover.cam_from_mount.t - t.cam_from_mount.t).norm();
    char line[160];
    std::snprintf(line, sizeof line, "camera rotation error %.4f deg, translation error %.3f mm\n",
                  RadToDeg(rot), trans * 1e3);
    text += line;
    j["truth"] = {{"rover", truth_file},
                  {"camera_rotation_error_rad", rot},
                  {"camera_translation_error_m", trans}};
  }
  text +=
      "\nwrote " + a.out + " (rover file), " + a.out + ".report.json, " + a.out + ".report.txt\n";
  io::WriteFileWhole(a.out + ".report.json", j.dump(2) + "\n");
  io::WriteFileWhole(a.out + ".report.txt", text);
  std::fputs(text.c_str(), stdout);
  std::fflush(stdout);
}

}  // namespace

void RegisterCalibrateCommand(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* c = app.add_subcommand(
      "calibrate",
      "Estimate the camera-to-mount pose and the joint zero offsets from a calibration log");
  c->add_option(
       "log", a->log,
       "Log folder or bag (.bag, .mcap, .db3) (with reference/data.csv for the zero offsets)")
      ->required();
  AddBagOptions(c, &a->bag);
  c->add_option("--out", a->out,
                "Calibrated rover file to write (and FILE.report.json, FILE.report.txt)")
      ->required();
  c->add_option("--rover", a->rover, "Nominal rover file (default: the log's rover.yaml)");
  c->add_option("--camera", a->camera, "Camera file (default: the log's camera.yaml)");
  c->add_option("--measurements", a->measurements,
                "Use a measurements.jsonl from `optikin measure` instead of the images");
  c->add_option("--save-measurements", a->save_measurements,
                "Also keep what was measured in this file (for --measurements next time)");
  c->add_option("--frames", a->frames, "Use at most this many frames, spread over the log")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  c->add_option("--offsets", a->offsets,
                "Joints whose zero offsets to estimate, comma-separated (default: all but wheels)")
      ->delimiter(',')
      ->each([a](const std::string&) { a->offsets_given = true; });
  c->add_option("--tag-corner-fixed-sigma", a->tag_corner_fixed_sigma,
                "Each tag corner's error that is the same in every frame [rad] (0: none; "
                "docs/calibration.md)")
      ->check(CLI::Range(0.0, 0.1))
      ->capture_default_str();
  c->add_flag("--no-offsets", a->no_offsets, "Estimate no zero offsets (the camera pose only)");
  c->add_flag("--no-camera", a->no_camera, "Hold the camera pose (estimate zero offsets only)");
  c->add_option("--hold", a->hold,
                "Parameters to hold at the rover file's values, comma-separated (e.g. "
                "camera.translation_z,front_steer)")
      ->delimiter(',');
  c->callback([a] { RunCalibrate(*a); });
}

}  // namespace optikin::tools

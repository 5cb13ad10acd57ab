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

#include "commands.h"
#include "optikin/core/error.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/estimate/sequential_estimator.h"
#include "optikin/io/camera_io.h"
#include "optikin/io/log.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/states_io.h"
#include "optikin/measure/measurer.h"

namespace optikin::tools {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct EstimateArgs {
  std::string log, out, method = "joint", rover, camera, measurements;
  bool write_measurements = false;
  int flow_tracks = estimate::JointOptions().max_flow_tracks_per_wheel;
  std::vector<std::string> use = {"tags", "colour", "correction", "flow"};
};

// Errors against the truth, per joint.
struct Score {
  std::vector<double> sum_abs, max_abs;
  std::vector<int> n, within_2sigma;
  int frames = 0, estimated = 0;
  std::vector<double> solve_ms;
  explicit Score(std::size_t joints)
      : sum_abs(joints, 0), max_abs(joints, 0), n(joints, 0), within_2sigma(joints, 0) {}
  void Add(const estimate::StateEstimate* e, const std::vector<double>& truth) {
    ++frames;
    if (!e || !e->status.estimated) return;
    ++estimated;
    for (std::size_t j = 0; j < truth.size(); ++j) {
      if (std::isnan(truth[j])) continue;
      const double err = std::abs(e->state[long(j)] - truth[j]);
      sum_abs[j] += err;
      max_abs[j] = std::max(max_abs[j], err);
      ++n[j];
      if (err <= 2 * e->sigma(int(j))) ++within_2sigma[j];
    }
  }
};

struct Method {
  std::string name;
  std::unique_ptr<estimate::JointEstimator> joint;
  std::unique_ptr<estimate::SequentialEstimator> sequential;
  std::unique_ptr<io::StatesWriter> writer;
  std::optional<estimate::StateEstimate> last;
  std::optional<Score> score;
  std::vector<double> ms;

  estimate::StateEstimate Estimate(const measure::FrameMeasurements& f) {
    const auto t0 = Clock::now();
    estimate::StateEstimate e = joint ? joint->Estimate(f) : sequential->Estimate(f);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    last = e;
    return e;
  }
  void Reset() {
    if (joint) joint->Reset();
    if (sequential) sequential->Reset();
    last.reset();
    ms.clear();
  }
  // Where the measurer should look at time t; false: nowhere known (full-frame detection).
  bool Predict(TimestampNs t, Eigen::VectorXd* x) const {
    if (joint) return joint->Predict(t, x);
    if (!last || !last->status.estimated) return false;
    *x = last->state;
    return true;
  }
};

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

bool IsAngle(const kinematics::RoverModel& rover, std::size_t s) {
  const int j = rover.JointIndex(rover.state_names[s]);
  return j < 0 || rover.joints[std::size_t(j)].type != kinematics::JointType::kPrismatic;
}

void PrintSummary(const kinematics::RoverModel& rover, const std::vector<Method>& methods,
                  const std::string& path) {
  nlohmann::json out;
  std::printf("\nagainst the truth (%s):\n", path.c_str());
  std::printf("%-20s", "joint");
  for (const Method& m : methods) std::printf(" | %-12s MAE      max   in 2σ", m.name.c_str());
  std::printf("\n");
  for (std::size_t j = 0; j < rover.state_names.size(); ++j) {
    const bool angle = IsAngle(rover, j);
    std::printf("%-20s", rover.state_names[j].c_str());
    for (const Method& m : methods) {
      const Score& s = *m.score;
      const double k = angle ? 180 / kPi : 1000;
      const double mae = s.n[j] ? s.sum_abs[j] / s.n[j] : std::nan("");
      const double cover = s.n[j] ? 100.0 * s.within_2sigma[j] / s.n[j] : std::nan("");
      std::printf(" | %9.4f %-3s %8.4f %5.1f%%", mae * k, angle ? "deg" : "mm", s.max_abs[j] * k,
                  cover);
      out[m.name]["joints"][rover.state_names[j]] = {{"mae", mae},
                                                     {"max_abs", s.max_abs[j]},
                                                     {"within_2sigma", cover / 100},
                                                     {"frames", s.n[j]},
                                                     {"unit", angle ? "rad" : "m"}};
    }
    std::printf("\n");
  }
  for (const Method& m : methods) {
    std::printf("%s: %d of %d frames estimated; solve median %.3f ms per frame\n", m.name.c_str(),
                m.score->estimated, m.score->frames, Median(m.ms));
    out[m.name]["frames"] = m.score->frames;
    out[m.name]["estimated"] = m.score->estimated;
    out[m.name]["solve_ms_median"] = Median(m.ms);
  }
  std::ofstream f(path);
  f << out.dump(2) << '\n';
  if (!f) throw IoError("cannot write " + path);
}

void Run(const EstimateArgs& a) {
  const io::Log log = io::ReadLog(a.log);
  const std::string rover_file = !a.rover.empty() ? a.rover : log.rover_file;
  if (rover_file.empty())
    throw UsageError(a.log + " has no rover.yaml: give the rover with --rover");
  io::RoverSetup setup = io::ReadRoverSetup(rover_file);
  if (!a.camera.empty()) {
    setup.camera = io::ReadCamera(a.camera);
  } else if (!log.camera_file.empty()) {
    setup.camera = io::ReadCamera(log.camera_file);
  }
  const kinematics::RoverModel& rover = setup.rover;
  fs::create_directories(a.out);

  std::vector<Method> methods;
  auto add = [&](const std::string& name, const std::string& suffix) {
    Method m;
    m.name = name;
    if (name == "joint") {
      estimate::JointOptions jo;
      jo.max_flow_tracks_per_wheel = a.flow_tracks;
      auto uses = [&](const char* what) {
        return std::find(a.use.begin(), a.use.end(), what) != a.use.end();
      };
      jo.use_tags = uses("tags");
      jo.use_colour = uses("colour");
      jo.use_correction = uses("correction");
      jo.use_flow = uses("flow");
      m.joint = std::make_unique<estimate::JointEstimator>(rover, jo);
    } else
      m.sequential = std::make_unique<estimate::SequentialEstimator>(rover);
    m.writer = std::make_unique<io::StatesWriter>(a.out + "/states" + suffix + ".csv",
                                                  a.out + "/covariance" + suffix + ".jsonl",
                                                  rover.state_names);
    if (log.truth) m.score.emplace(rover.state_names.size());
    methods.push_back(std::move(m));
  };
  if (a.method == "joint" || a.method == "both") add("joint", "");
  if (a.method == "sequential") add("sequential", "");
  if (a.method == "both") add("sequential", "_sequential");

  std::unique_ptr<io::MeasurementsReader> reader;
  std::unique_ptr<measure::Measurer> measurer;
  if (!a.measurements.empty())
    reader = std::make_unique<io::MeasurementsReader>(a.measurements);
  else
    measurer = std::make_unique<measure::Measurer>(rover, setup.camera);
  std::unique_ptr<io::MeasurementsWriter> measurements_out;
  if (a.write_measurements && measurer)
    measurements_out = std::make_unique<io::MeasurementsWriter>(a.out + "/measurements.jsonl");
  measure::FrameMeasurements pending;
  bool have_pending = false, reader_done = false;
  int unmatched = 0, skipped = 0;
  bool last_had_tags = false;
  bool started = false;  // an estimate has been made: the start-up double measure is done
  const bool tty = isatty(STDERR_FILENO);
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    const TimestampNs t = log.frames[i].timestamp_ns;
    measure::FrameMeasurements fm;
    std::string none_status, none_message;
    if (reader) {
      while (!reader_done && (!have_pending || pending.timestamp_ns < t)) {
        if (have_pending) ++unmatched;
        have_pending = reader->Next(&pending);
        reader_done = !have_pending;
      }
      if (have_pending && pending.timestamp_ns == t) {
        fm = std::move(pending);
        have_pending = false;
        measure::BindToModel(rover, &fm);
      } else {
        none_status = "no_measurements";
        none_message = "no line for this frame in " + a.measurements;
      }
    } else {
      try {
        const Image im = io::ReadImage(log.ImagePath(i));
        Eigen::VectorXd x;
        const bool have = methods.front().Predict(t, &x);
        fm = measurer->Measure(im, t, have ? x.data() : nullptr, have && !last_had_tags);
        if (!have && !started) {
          // Start-up: the full-frame tags place the axles; measure the frame again from there,
          // so that it has colour markers and the treads are unrolled with the right geometry.
          for (Method& m : methods) m.Estimate(fm);
          if (methods.front().Predict(t, &x)) {
            for (Method& m : methods) m.Reset();
            fm = measurer->Measure(im, t, x.data());
          }
        }
        if (measurements_out) measurements_out->Append(fm);
      } catch (const Error& e) {
        none_status = "failed";
        none_message = e.what();
        measurer->Reset();
        ++skipped;
        std::fprintf(stderr, "%sskipped frame %lld: %s\n", tty ? "\n" : "", (long long)t, e.what());
      }
    }
    std::vector<double> truth;
    if (log.truth) truth = io::InterpolateJoints(*log.truth, rover.state_names, t);
    if (none_status.empty()) {
      last_had_tags =
          std::any_of(fm.measurements.begin(), fm.measurements.end(),
                      [](const auto& m) { return m.type == measure::MeasurementType::kTagCorner; });
      started = true;
      for (Method& m : methods) {
        const estimate::StateEstimate e = m.Estimate(fm);
        m.writer->Append(t, &e);
        if (m.score) m.score->Add(&e, truth);
      }
    } else {
      for (Method& m : methods) {
        m.writer->Append(t, nullptr, none_status, none_message);
        if (m.score) m.score->Add(nullptr, truth);
      }
    }
    if (tty || i + 1 == log.frames.size() || i % 100 == 0) {
      std::fprintf(stderr, "%sestimate %zu/%zu frames", tty ? "\r" : "", i + 1, log.frames.size());
      if (!tty || i + 1 == log.frames.size()) std::fprintf(stderr, "\n");
    }
  }
  for (Method& m : methods) m.writer->Close();
  if (measurements_out) measurements_out->Close();
  std::printf("%zu frames (%d skipped", log.frames.size(), skipped);
  if (reader) std::printf(", %d measurement lines for no frame", unmatched);
  std::printf(")\nwrote %s/states*.csv and covariance*.jsonl\n", a.out.c_str());
  if (log.truth) PrintSummary(rover, methods, a.out + "/truth_summary.json");
}

}  // namespace

void RegisterEstimateCommand(CLI::App& app) {
  auto a = std::make_shared<EstimateArgs>();
  CLI::App* c = app.add_subcommand("estimate", "The rover's joint state in every frame of a log");
  c->add_option("log", a->log, "Log folder")->required();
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
  c->add_flag("--write-measurements", a->write_measurements,
              "Also write what the detectors saw to DIR/measurements.jsonl (for --measurements)");
  c->callback([a] { Run(*a); });
}

}  // namespace optikin::tools

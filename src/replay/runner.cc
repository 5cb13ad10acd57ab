#include "optikin/replay/runner.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <future>
#include <memory>
#include <optional>

#include "optikin/core/error.h"
#include "optikin/estimate/sequential_estimator.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/states_io.h"
#include "optikin/measure/measurer.h"

namespace optikin::replay {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Method {
  std::unique_ptr<estimate::JointEstimator> joint;
  std::unique_ptr<estimate::SequentialEstimator> sequential;
  std::unique_ptr<io::StatesWriter> writer;
  std::optional<estimate::StateEstimate> last;
  MethodRun run;

  estimate::StateEstimate Estimate(const measure::FrameMeasurements& f, double* ms) {
    const auto t0 = Clock::now();
    estimate::StateEstimate e = joint ? joint->Estimate(f) : sequential->Estimate(f);
    *ms = MsSince(t0);
    last = e;
    return e;
  }
  void Reset() {
    if (joint) joint->Reset();
    if (sequential) sequential->Reset();
    last.reset();
  }
  // Where the measurer should look at time t; false: nowhere known (full-frame detection).
  bool Predict(TimestampNs t, Eigen::VectorXd* x) const {
    if (joint) return joint->Predict(t, x);
    if (!last || !last->status.estimated) return false;
    *x = last->state;
    return true;
  }
};

}  // namespace

RunResult RunLog(const io::Log& log, const io::RoverSetup& setup, const RunOptions& o) {
  const kinematics::RoverModel& rover = setup.rover;
  if (o.methods.empty()) throw UsageError("no estimation method to run");
  std::vector<Method> methods;
  for (const MethodOutput& out : o.methods) {
    Method m;
    m.run.method = out.method;
    if (out.method == "joint")
      m.joint = std::make_unique<estimate::JointEstimator>(rover, o.joint);
    else if (out.method == "sequential")
      m.sequential = std::make_unique<estimate::SequentialEstimator>(rover);
    else
      throw UsageError("unknown method '" + out.method + "' (expected joint or sequential)");
    m.writer =
        std::make_unique<io::StatesWriter>(out.states_path, out.covariance_path, rover.state_names);
    methods.push_back(std::move(m));
  }
  // The joint method's prediction gates the measurements when it runs; else the first method's.
  const auto gate =
      std::find_if(methods.begin(), methods.end(), [](const Method& m) { return bool(m.joint); });
  const Method& gating = gate != methods.end() ? *gate : methods.front();

  std::unique_ptr<io::MeasurementsReader> reader;
  std::unique_ptr<measure::Measurer> measurer;
  if (!o.measurements_file.empty())
    reader = std::make_unique<io::MeasurementsReader>(o.measurements_file);
  else
    measurer = std::make_unique<measure::Measurer>(rover, setup.camera, o.measure);
  std::unique_ptr<io::MeasurementsWriter> measurements_out;
  if (!o.measurements_out.empty() && measurer)
    measurements_out = std::make_unique<io::MeasurementsWriter>(o.measurements_out);

  // Images are decoded ahead on other threads, kPrefetch frames at a time: decoding a
  // 1280 x 1024 PNG takes twice as long as measuring and estimating it. The results are the
  // same as decoding in turn.
  constexpr std::size_t kPrefetch = 2;
  std::deque<std::future<Image>> ahead;  // images of frames i, i + 1, ...
  std::size_t next_to_read = 0;
  auto read_ahead = [&](std::size_t upto) {
    for (; next_to_read < std::min(upto, log.frames.size()); ++next_to_read)
      ahead.push_back(
          std::async(o.prefetch_images ? std::launch::async : std::launch::deferred,
                     [path = log.ImagePath(next_to_read)] { return io::ReadImage(path); }));
  };

  RunResult result;
  result.frames = log.frames.size();
  measure::FrameMeasurements pending;
  bool have_pending = false, reader_done = false;
  bool last_had_tags = false;
  bool started = false;  // an estimate has been made: the start-up double measure is done
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    if (o.stop && o.stop->load()) {
      result.interrupted = true;
      break;
    }
    const TimestampNs t = log.frames[i].timestamp_ns;
    measure::FrameMeasurements fm;
    std::string none_status, none_message;
    const auto t_measure = Clock::now();
    double read_ms = 0;
    if (reader) {
      while (!reader_done && (!have_pending || pending.timestamp_ns < t)) {
        if (have_pending) ++result.unmatched;
        have_pending = reader->Next(&pending);
        reader_done = !have_pending;
      }
      if (have_pending && pending.timestamp_ns == t) {
        fm = std::move(pending);
        have_pending = false;
        measure::BindToModel(rover, &fm);
      } else {
        none_status = "no_measurements";
        none_message = "no line for this frame in " + o.measurements_file;
      }
    } else {
      try {
        read_ahead(i + 1 + kPrefetch);
        std::future<Image> this_image = std::move(ahead.front());
        ahead.pop_front();
        const Image im = this_image.get();  // rethrows the reader's error
        read_ms = MsSince(t_measure);
        Eigen::VectorXd x;
        const bool have = gating.Predict(t, &x);
        fm = measurer->Measure(im, t, have ? x.data() : nullptr, have && !last_had_tags);
        if (!have && !started) {
          // Start-up: the full-frame tags place the axles; measure the frame again from there,
          // so that it has colour markers and the treads are unrolled with the right geometry.
          for (Method& m : methods) {
            double ms = 0;
            m.Estimate(fm, &ms);
          }
          if (gating.Predict(t, &x)) {
            for (Method& m : methods) m.Reset();
            fm = measurer->Measure(im, t, x.data());
          }
        }
        if (measurements_out) measurements_out->Append(fm);
      } catch (const Error& e) {
        none_status = "failed";
        none_message = e.what();
        measurer->Reset();
        ++result.skipped;
        if (o.skipped) o.skipped(t, e.what());
      }
    }
    const double measure_ms = MsSince(t_measure);
    result.read_ms.push_back(read_ms);
    result.measure_ms.push_back(measure_ms - read_ms);
    if (none_status.empty()) {
      last_had_tags =
          std::any_of(fm.measurements.begin(), fm.measurements.end(),
                      [](const auto& m) { return m.type == measure::MeasurementType::kTagCorner; });
      started = true;
      for (Method& m : methods) {
        double ms = 0;
        const estimate::StateEstimate e = m.Estimate(fm, &ms);
        m.writer->Append(t, &e);
        m.run.estimate_ms.push_back(ms);
        m.run.ms_per_frame.push_back(measure_ms + ms);
      }
    } else {
      for (Method& m : methods) m.writer->Append(t, nullptr, none_status, none_message);
    }
    result.processed = i + 1;
    if (o.progress) o.progress(i + 1, log.frames.size());
  }
  for (Method& m : methods) {
    m.writer->Close();
    result.methods.push_back(std::move(m.run));
  }
  if (measurements_out) measurements_out->Close();
  return result;
}

Report NewReport(const io::Log& log, const RunResult& run, const std::string& reference,
                 std::vector<JointInfo> joints) {
  Report r;
  r.log = log.dir;
  r.reference = reference;
  r.frames = int(run.frames);
  r.frames_processed = int(run.processed);
  r.frames_skipped = run.skipped;
  r.interrupted = run.interrupted;
  if (log.frames.size() > 1)
    r.duration_s = 1e-9 * double(log.frames.back().timestamp_ns - log.frames.front().timestamp_ns);
  r.joints = std::move(joints);
  return r;
}

}  // namespace optikin::replay

#include "optikin/replay/runner.h"

#include <chrono>
#include <functional>
#include <memory>

#include "optikin/core/clock.h"
#include "optikin/core/error.h"
#include "optikin/estimate/smoother.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/states_io.h"
#include "optikin/replay/pipeline.h"

namespace optikin::replay {

RunResult RunLog(const io::Log& log, const io::RoverSetup& setup, const RunOptions& o) {
  const kinematics::RoverModel& rover = setup.rover;
  if (o.methods.empty()) throw UsageError("no estimation method to run");
  PipelineOptions po;
  po.methods.clear();
  for (const MethodOutput& out : o.methods) po.methods.push_back(out.method);
  po.joint = o.joint;
  po.measure = o.measure;
  Pipeline pipeline(setup, po);  // throws for an unknown method, before any file is opened
  std::vector<std::unique_ptr<io::StatesWriter>> writers;
  std::vector<estimate::FixedLagSmoother> smoothers;
  std::vector<bool> is_wheel;
  for (const JointInfo& j : DescribeJoints(rover)) is_wheel.push_back(j.wheel);
  const std::vector<int> smoothed = estimate::StatesToSmooth(o.smooth, is_wheel);
  RunResult result;
  result.frames = log.frames.size();
  result.smoothed = smoothed.empty() ? "none" : o.smooth;
  result.smooth_lag = o.smooth_lag;
  for (const MethodOutput& out : o.methods) {
    writers.push_back(std::make_unique<io::StatesWriter>(out.states_path, out.covariance_path,
                                                         rover.state_names));
    smoothers.emplace_back(smoothed, o.smooth_lag);
    result.methods.push_back({out.method, {}, {}});
  }
  // A frame goes to its method's smoother, and what the smoother hands back to the file.
  auto append = [&](std::size_t k, std::vector<estimate::SmootherFrame> done) {
    for (estimate::SmootherFrame& f : done)
      writers[k]->Append(f.timestamp_ns, f.has_estimate ? &f.estimate : nullptr, f.status,
                         f.message);
  };
  auto write = [&](std::size_t k, estimate::SmootherFrame f) {
    append(k, smoothers[k].Push(std::move(f)));
  };
  auto flush = [&] {
    for (std::size_t k = 0; k < writers.size(); ++k) append(k, smoothers[k].Flush());
  };
  // Should a frame throw, the frames the smoothers hold still reach the .partial files.
  struct FlushOnUnwind {
    std::function<void()> flush;
    ~FlushOnUnwind() {
      try {
        flush();
      } catch (...) {
      }
    }
  } flush_on_unwind{flush};
  std::unique_ptr<io::MeasurementsReader> reader;
  if (!o.measurements_file.empty())
    reader = std::make_unique<io::MeasurementsReader>(o.measurements_file);
  std::unique_ptr<io::MeasurementsWriter> measurements_out;
  if (!o.measurements_out.empty() && !reader)
    measurements_out = std::make_unique<io::MeasurementsWriter>(o.measurements_out);

  // Images are decoded ahead on other threads: decoding a 1280 x 1024 PNG takes longer than
  // measuring and estimating it. The results are the same as decoding in turn.
  LogFrameSource source(log, o.prefetch_images ? 2 : 0);
  measure::FrameMeasurements pending;
  bool have_pending = false, reader_done = false;
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    if (o.stop && o.stop->load()) {
      result.interrupted = true;
      break;
    }
    const TimestampNs t = log.frames[i].timestamp_ns;
    FrameResult r;
    double read_ms = 0;
    if (reader) {
      while (!reader_done && (!have_pending || pending.timestamp_ns < t)) {
        if (have_pending) ++result.unmatched;
        have_pending = reader->Next(&pending);
        reader_done = !have_pending;
      }
      if (have_pending && pending.timestamp_ns == t) {
        measure::BindToModel(rover, &pending);
        r = pipeline.Process(std::move(pending));
        have_pending = false;
      } else {
        r.timestamp_ns = t;
        r.skipped = "no line for this frame in " + o.measurements_file;
      }
    } else {
      const auto t_wait = Clock::now();
      Frame frame;
      if (!source.Next(&frame)) break;  // (the source holds exactly the log's frames)
      read_ms = MsSince(t_wait);
      r = pipeline.Process(frame);
      if (!r.skipped.empty()) {
        ++result.skipped;
        result.skipped_frames.push_back({t, r.skipped});
        if (o.skipped) o.skipped(t, r.skipped);
      } else if (measurements_out) {
        measurements_out->Append(r.measurements);
      }
    }
    const double measure_ms = reader ? 0.0 : r.times.total_ms - r.times.estimate_ms;
    result.read_ms.push_back(read_ms);
    result.measure_ms.push_back(measure_ms);
    if (r.skipped.empty()) {
      for (std::size_t k = 0; k < writers.size(); ++k) {
        estimate::SmootherFrame f;
        f.timestamp_ns = t;
        f.has_estimate = true;
        f.estimate = std::move(r.estimates[k]);
        f.status = "failed";  // (StatesWriter's word for an estimate that is not estimated)
        write(k, std::move(f));
        result.methods[k].estimate_ms.push_back(r.times.method_ms[k]);
        result.methods[k].ms_per_frame.push_back(read_ms + measure_ms + r.times.method_ms[k]);
      }
    } else {
      for (std::size_t k = 0; k < writers.size(); ++k) {
        estimate::SmootherFrame f;
        f.timestamp_ns = t;
        f.status = reader ? "no_measurements" : "failed";
        f.message = r.skipped;
        write(k, std::move(f));
      }
    }
    result.processed = i + 1;
    if (o.progress) o.progress(i + 1, log.frames.size());
  }
  flush();
  for (auto& w : writers) w->Close();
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
  for (const SkippedFrame& f : run.skipped_frames)
    r.skipped_frames.push_back({f.timestamp_ns, f.reason});
  r.warnings = log.warnings;
  r.interrupted = run.interrupted;
  if (log.frames.size() > 1)
    r.duration_s = 1e-9 * double(log.frames.back().timestamp_ns - log.frames.front().timestamp_ns);
  r.joints = std::move(joints);
  r.smoothed = run.smoothed;
  r.smooth_lag = run.smooth_lag;
  return r;
}

}  // namespace optikin::replay

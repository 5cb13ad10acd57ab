#include "optikin/replay/pipeline.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <optional>

#include "optikin/core/clock.h"
#include "optikin/core/error.h"
#include "optikin/estimate/sequential_estimator.h"

namespace optikin::replay {
namespace {

struct Method {
  std::unique_ptr<estimate::JointEstimator> joint;
  std::unique_ptr<estimate::SequentialEstimator> sequential;
  std::optional<estimate::StateEstimate> last;

  estimate::StateEstimate Estimate(const measure::FrameMeasurements& f) {
    estimate::StateEstimate e = joint ? joint->Estimate(f) : sequential->Estimate(f);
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

bool HasTags(const measure::FrameMeasurements& f) {
  return std::any_of(f.measurements.begin(), f.measurements.end(),
                     [](const auto& m) { return m.type == measure::MeasurementType::kTagCorner; });
}

}  // namespace

void DecodeFrame(const io::Log& log, std::size_t i, Frame* frame) {
  const auto t0 = Clock::now();
  frame->error.clear();
  try {
    frame->image = log.ReadFrame(i);
  } catch (const Error& e) {
    frame->image = Image();
    frame->error = e.what();
  }
  frame->decode_ms = MsSince(t0);
}

LogFrameSource::LogFrameSource(const io::Log& log, int ahead) : log_(log), ahead_(ahead) {}

// The pending decodes finish in their futures' destructors (std::async's); deferred ones are
// dropped without running.
LogFrameSource::~LogFrameSource() = default;

void LogFrameSource::Fill() {
  const std::size_t want = std::size_t(std::max(1, ahead_ + 1));
  while (pending_.size() < want && next_to_read_ < log_.frames.size()) {
    const std::size_t i = next_to_read_++;
    pending_.push_back(std::async(ahead_ > 0 ? std::launch::async : std::launch::deferred,
                                  [this, i, t = log_.frames[i].timestamp_ns] {
                                    Frame f;
                                    f.timestamp_ns = t;
                                    DecodeFrame(log_, i, &f);
                                    return f;
                                  }));
  }
}

bool LogFrameSource::Next(Frame* frame) {
  Fill();
  if (pending_.empty()) return false;
  *frame = pending_.front().get();
  pending_.pop_front();
  Fill();  // keep the decoding threads busy while this frame is processed
  return true;
}

struct Pipeline::Impl {
  const io::RoverSetup& setup;
  PipelineOptions opt;
  std::vector<Method> methods;
  std::size_t gating = 0;  // the method whose prediction gates the measuring
  measure::Measurer measurer;
  bool last_had_tags = false;
  bool started = false;  // an estimate has been made: the start-up measures are done
  static constexpr int kStartMeasurePasses = 2;  // measures from an estimate at start-up

  Impl(const io::RoverSetup& s, const PipelineOptions& o)
      : setup(s), opt(o), measurer(s.rover, s.camera, o.measure) {
    if (opt.methods.empty()) throw UsageError("no estimation method to run");
    for (const std::string& name : opt.methods) {
      Method m;
      if (name == "joint")
        m.joint = std::make_unique<estimate::JointEstimator>(setup.rover, opt.joint);
      else if (name == "sequential")
        m.sequential = std::make_unique<estimate::SequentialEstimator>(setup.rover);
      else
        throw UsageError("unknown method '" + name + "' (expected joint or sequential)");
      methods.push_back(std::move(m));
    }
    const auto it = std::find(opt.methods.begin(), opt.methods.end(), "joint");
    gating = it != opt.methods.end() ? std::size_t(it - opt.methods.begin()) : 0;
  }

  void EstimateAll(FrameResult* r) {
    const auto t0 = Clock::now();
    r->estimates.clear();
    r->times.method_ms.clear();
    for (std::size_t k = 0; k < methods.size(); ++k) {
      const auto t_method = Clock::now();
      try {
        r->estimates.push_back(methods[k].Estimate(r->measurements));
      } catch (const std::exception& e) {
        // Nothing throws out of the per-frame loop: this frame fails for this method and the
        // next one starts afresh (the estimators report their own failures in the status; an
        // exception here is a bug in optikin, so it says so).
        estimate::StateEstimate failed;
        failed.timestamp_ns = r->measurements.timestamp_ns;
        failed.status.message = std::string("internal error (please report): ") + e.what();
        r->estimates.push_back(std::move(failed));
        methods[k].Reset();
      }
      r->times.method_ms.push_back(MsSince(t_method));
      if (methods[k].joint) {
        r->times.solve_ms += r->estimates.back().status.solve_ms;
        r->times.covariance_ms += r->estimates.back().status.covariance_ms;
      }
    }
    r->times.estimate_ms = MsSince(t0);
    last_had_tags = HasTags(r->measurements);
    started = true;
  }

  FrameResult Process(const Frame& frame) {
    const auto t_start = Clock::now();
    FrameResult r;
    r.timestamp_ns = frame.timestamp_ns;
    r.times.decode_ms = frame.decode_ms;
    if (!frame.error.empty()) {
      // A frame lost before it was measured (missing, corrupt): the measurer keeps the last
      // frame's treads, so the next frame's flow spans the gap and the joint method uses it (its
      // previous estimate is that frame's). Measured wheel angles stay continuous across gaps.
      r.skipped = frame.error;
      r.times.total_ms = MsSince(t_start);
      return r;
    }
    try {
      auto t0 = Clock::now();
      Eigen::VectorXd x;
      const bool have = methods[gating].Predict(frame.timestamp_ns, &x);
      r.times.predict_ms = MsSince(t0);
      r.measurements = measurer.Measure(frame.image, frame.timestamp_ns, have ? x.data() : nullptr,
                                        have && !last_had_tags);
      if (!have && !started) {
        // Start-up: the full-frame tags place the axles; measure the frame again from there,
        // so that it has colour markers and the treads are unrolled with the right geometry,
        // and once more from that estimate. The full-frame corners (0.4 px) can leave an axle
        // seen only through its knuckles far enough off that a tread is unrolled where a tag
        // plate lies, and its patch taken for the wheel's marker (world 13 of the randomised
        // worlds: a front wheel a radian off with a sd of 0.08 rad, docs/estimation.md).
        for (int pass = 0; pass < kStartMeasurePasses; ++pass) {
          for (Method& m : methods) m.Estimate(r.measurements);
          if (!methods[gating].Predict(frame.timestamp_ns, &x)) break;
          for (Method& m : methods) m.Reset();
          measurer.Reset();  // the same frame again: no flow from it to itself
          r.measurements = measurer.Measure(frame.image, frame.timestamp_ns, x.data());
        }
      }
      r.times.measure = r.measurements.times;
    } catch (const Error& e) {
      Skip(e.what(), &r);
      r.times.total_ms = MsSince(t_start);
      return r;
    } catch (const std::exception& e) {  // (OpenCV's, the allocator's: a bug, or no memory)
      Skip(std::string("internal error while measuring (please report): ") + e.what(), &r);
      r.times.total_ms = MsSince(t_start);
      return r;
    }
    EstimateAll(&r);
    r.times.total_ms = MsSince(t_start);
    return r;
  }

  FrameResult Process(measure::FrameMeasurements measurements) {
    const auto t_start = Clock::now();
    FrameResult r;
    r.timestamp_ns = measurements.timestamp_ns;
    r.measurements = std::move(measurements);
    EstimateAll(&r);
    r.times.total_ms = MsSince(t_start);
    return r;
  }

  // A frame that failed while being measured: the measurer may hold half of it, so the next
  // frame has no previous tread to track from.
  void Skip(const std::string& why, FrameResult* r) {
    r->skipped = why;
    measurer.Reset();
  }
};

Pipeline::Pipeline(const io::RoverSetup& setup, const PipelineOptions& options)
    : impl_(std::make_unique<Impl>(setup, options)) {}
Pipeline::~Pipeline() = default;

FrameResult Pipeline::Process(const Frame& frame) { return impl_->Process(frame); }
FrameResult Pipeline::Process(measure::FrameMeasurements measurements) {
  return impl_->Process(std::move(measurements));
}
const std::vector<std::string>& Pipeline::methods() const { return impl_->opt.methods; }

void Pipeline::Reset() {
  for (Method& m : impl_->methods) m.Reset();
  impl_->measurer.Reset();
  impl_->last_had_tags = false;
  impl_->started = false;
}

std::size_t RunStream(FrameSource& source, Pipeline& pipeline,
                      const std::function<void(FrameResult&)>& sink,
                      const std::atomic<bool>* stop) {
  std::size_t n = 0;
  Frame frame;
  while (!(stop && stop->load()) && source.Next(&frame)) {
    FrameResult r = pipeline.Process(frame);
    sink(r);
    ++n;
  }
  return n;
}

}  // namespace optikin::replay

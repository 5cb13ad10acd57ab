// The streaming pipeline (docs/pipeline.md): frames in, per-frame measurements, estimates and
// covariances out, in order, with bounded memory. A log or a user's own camera driver feeds it
// through FrameSource; `Pipeline::Process` is the whole per-frame work and can also be called
// directly, one frame at a time, from a live loop.
//
// What runs where: measuring frame k+1 needs frame k's estimate (its prediction gates every
// detector), so frames cannot be measured ahead. What can overlap does: images are decoded ahead
// on other threads (LogFrameSource), and with two measuring threads the tracked tags are measured
// beside the markers and the treads. Results are identical to the single-threaded run.
#pragma once

#include <atomic>
#include <cstddef>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "optikin/core/image.h"
#include "optikin/core/types.h"
#include "optikin/estimate/estimate.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/measure/measurer.h"

namespace optikin::replay {

// One camera frame as it arrives.
struct Frame {
  TimestampNs timestamp_ns = 0;
  Image image;           // RGB, the camera's size
  std::string error;     // non-empty: the frame could not be read or decoded (skipped, reported)
  double decode_ms = 0;  // what reading and decoding it cost (on whichever thread did it)
};

// Where frames come from, in time order. Implement this to feed the pipeline from a camera
// driver: Next() may block until the next frame arrives; false ends the stream.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual bool Next(Frame* frame) = 0;
  // Frames expected in all (for progress reports); 0 when unknown (a live camera).
  virtual std::size_t Size() const { return 0; }
};

// The frames of a log folder, decoded `ahead` frames in advance on as many threads (0: in turn
// on the caller's thread). A missing or corrupt image gives a Frame with `error` set.
class LogFrameSource : public FrameSource {
 public:
  explicit LogFrameSource(const io::Log& log, int ahead = 2);
  ~LogFrameSource() override;
  bool Next(Frame* frame) override;
  std::size_t Size() const override { return log_.frames.size(); }

 private:
  void Fill();
  const io::Log& log_;
  int ahead_;
  std::size_t next_to_read_ = 0;
  std::deque<std::future<Frame>> pending_;
};

// Reads and decodes frame i of `log` (its image file or bag message) into `frame` (timestamp
// left alone): sets `error` instead
// of throwing.
void DecodeFrame(const io::Log& log, std::size_t i, Frame* frame);

struct PipelineOptions {
  // "joint" and/or "sequential": every method gets the same measurements. The joint method's
  // prediction gates the measuring when it runs, else the first method's.
  std::vector<std::string> methods = {"joint"};
  estimate::JointOptions joint;
  measure::MeasureOptions measure;
};

// Where one frame's time went [ms, wall clock].
struct StageTimes {
  double decode_ms = 0;           // reading and decoding the image (Frame::decode_ms)
  double predict_ms = 0;          // the prediction that gates the detectors
  measure::MeasureTimes measure;  // AprilTags, colour, treads, correction markers, flow
  double solve_ms = 0;            // the joint method's Ceres solve
  double covariance_ms = 0;       // the joint method's covariance
  double estimate_ms = 0;         // all methods' estimates, solve and covariance included
  std::vector<double> method_ms;  // each method's estimate, in PipelineOptions::methods order
  double total_ms = 0;            // Process(), decoding excluded
};

struct FrameResult {
  TimestampNs timestamp_ns = 0;
  measure::FrameMeasurements measurements;
  // One per method, in PipelineOptions::methods order; empty when the frame was skipped.
  std::vector<estimate::StateEstimate> estimates;
  std::string skipped;  // why the frame got no estimate (unreadable image, wrong size); or empty
  StageTimes times;
};

class Pipeline {
 public:
  // Throws UsageError for a method it does not know. `setup` must outlive the pipeline.
  Pipeline(const io::RoverSetup& setup, const PipelineOptions& options = {});
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // One frame, in time order: predict, measure (full-frame tag detection at start-up and after a
  // frame without tags), estimate with every method. Never throws for a bad frame: it comes back
  // with `skipped` set, and the next frame restarts the flow.
  FrameResult Process(const Frame& frame);
  // The same from measurements made elsewhere (bound to the rover: measure::BindToModel).
  FrameResult Process(measure::FrameMeasurements measurements);

  const std::vector<std::string>& methods() const;
  void Reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Runs `source` through `pipeline`, handing each result to `sink` in order, until the source
// ends or `stop` is set. Returns the frames processed.
std::size_t RunStream(FrameSource& source, Pipeline& pipeline,
                      const std::function<void(FrameResult&)>& sink,
                      const std::atomic<bool>* stop = nullptr);

}  // namespace optikin::replay

// One frame through the image layer: the link poses predicted, then each measurement kind in
// turn (tags, colour markers, the unrolled treads, correction markers, wheel flow), their
// measurements collected in that order. Each kind lives in its own file (docs/architecture.md).
#include "optikin/measure/measurer.h"

#include <chrono>
#include <future>
#include <iterator>
#include <opencv2/core/utility.hpp>

#include "colour_markers.h"
#include "common.h"
#include "correction_markers.h"
#include "optikin/core/error.h"
#include "tags.h"
#include "tread.h"
#include "wheel_flow.h"

namespace optikin::measure {

using kinematics::Rigid3d;

namespace {

using Clock = std::chrono::steady_clock;

// Milliseconds since *t0, and *t0 moved to now (for consecutive stages).
double MsSince(Clock::time_point* t0) {
  const Clock::time_point now = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - *t0).count();
  *t0 = now;
  return ms;
}

}  // namespace

struct Measurer::Impl {
  const kinematics::RoverModel rover;
  const camera::Camera cam;
  const MeasureOptions opt;
  const Linearizer lin;
  // The kinds hold references to the members above, declared before them.
  TagMeasurer tags;
  ColourMarkerMeasurer colour;
  Treads treads;
  CorrectionMarkerFinder correction;
  WheelFlow flow;
  std::vector<double> prev_state;  // the previous frame's prediction, for the flow
  TimestampNs prev_t = 0;          // and its time stamp

  Impl(const kinematics::RoverModel& r, const camera::Camera& c, const MeasureOptions& o)
      : rover(r),
        cam(c),
        opt(o),
        lin(cam.response()),
        tags(rover, cam, opt.tag, lin),
        colour(rover, cam, opt.colour_marker, lin),
        treads(rover, cam, opt.tread, lin),
        correction(rover, cam, opt.correction_marker, treads),
        flow(rover, cam, opt.wheel_flow, treads) {
    if (opt.opencv_threads >= 0) cv::setNumThreads(opt.opencv_threads);
  }

  void Reset() {
    flow.Forget();
    prev_state.clear();
  }

  FrameMeasurements Measure(const Image& rgb_in, TimestampNs t, const double* predicted,
                            bool full_frame) {
    if (rgb_in.width != cam.width() || rgb_in.height != cam.height() ||
        rgb_in.rgb.size() != std::size_t(rgb_in.width) * rgb_in.height * 3)
      throw InputError("frame " + std::to_string(t) + " ns", "image",
                       "expected the camera's " + std::to_string(cam.width()) + "x" +
                           std::to_string(cam.height()) + " px, got " +
                           std::to_string(rgb_in.width) + "x" + std::to_string(rgb_in.height) +
                           (rgb_in.rgb.empty() ? " (no pixel data)" : ""));
    Clock::time_point t_start = Clock::now();
    FrameMeasurements fm;
    fm.timestamp_ns = t;
    const cv::Mat rgb(rgb_in.height, rgb_in.width, CV_8UC3,
                      const_cast<std::uint8_t*>(rgb_in.rgb.data()));
    std::vector<Rigid3d> poses;
    if (predicted) kinematics::ForwardKinematics(rover, predicted, &poses);
    MeasureTimes& times = fm.times;
    auto t0 = Clock::now();
    // With two threads the tracked tags and the colour markers are measured beside the treads
    // (they share nothing but the image and the poses) and put first, as in one thread: the
    // same measurements in the same order.
    const bool beside = opt.tags && predicted && !full_frame && opt.threads > 1;
    std::future<FrameMeasurements> tags_beside;
    if (beside) {
      tags_beside = std::async(std::launch::async, [this, &rgb, &poses] {
        FrameMeasurements side;
        Clock::time_point start = Clock::now();
        tags.Track(rgb, poses, &side);
        side.times.tags_ms = MsSince(&start);
        if (opt.colour) {
          colour.Measure(rgb, poses, &side);
          side.times.colour_ms = MsSince(&start);
        }
        return side;
      });
    } else if (opt.tags) {
      if (!predicted || full_frame)
        tags.DetectFullFrame(rgb, &fm, !predicted);
      else
        tags.Track(rgb, poses, &fm);
      times.tags_ms = MsSince(&t0);
    }
    if (predicted) {
      if (opt.colour && !beside) {
        colour.Measure(rgb, poses, &fm);
        times.colour_ms = MsSince(&t0);
      }
      if (opt.correction || opt.flow) {
        std::vector<Unrolled> unrolled = treads.UnrollAll(rgb, poses);
        if (opt.flow)
          for (Unrolled& u : unrolled) flow.Prepare(&u);
        times.treads_ms = MsSince(&t0);
        if (opt.correction) {
          correction.Find(unrolled, poses, predicted, flow.AngleTracked(), &fm);
          times.correction_ms = MsSince(&t0);
        }
        if (opt.flow && !prev_state.empty()) {
          flow.Track(unrolled, poses, predicted, prev_state, &fm);
          fm.prev_timestamp_ns = prev_t;
          times.flow_ms = MsSince(&t0);
        } else {
          flow.ForgetTracks();  // no wheel tracked in this frame
        }
        flow.Keep(std::move(unrolled));
      }
      prev_state.assign(predicted, predicted + rover.num_states());
      prev_t = t;
    } else {
      Reset();
    }
    if (tags_beside.valid()) {
      FrameMeasurements side = tags_beside.get();
      fm.measurements.insert(fm.measurements.begin(),
                             std::make_move_iterator(side.measurements.begin()),
                             std::make_move_iterator(side.measurements.end()));
      fm.tags_rejected += side.tags_rejected;
      fm.tags_by_detector += side.tags_by_detector;
      fm.markers_dropped += side.markers_dropped;
      times.tags_ms = side.times.tags_ms;
      times.colour_ms = side.times.colour_ms;
    }
    times.total_ms = MsSince(&t_start);
    return fm;
  }
};

Measurer::Measurer(const kinematics::RoverModel& rover, const camera::Camera& camera,
                   const MeasureOptions& options)
    : impl_(std::make_unique<Impl>(rover, camera, options)) {}

Measurer::~Measurer() = default;

FrameMeasurements Measurer::Measure(const Image& rgb, TimestampNs timestamp_ns,
                                    const double* predicted, bool full_frame) {
  return impl_->Measure(rgb, timestamp_ns, predicted, full_frame);
}

void Measurer::Reset() { impl_->Reset(); }

}  // namespace optikin::measure

// What the image layer saw in one frame: bearings on the unit sphere with their tangent-plane
// covariance, each tied to the rover link and model point it belongs to (docs/measurements.md).
// Plain data: no OpenCV.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "optikin/camera/sphere.h"
#include "optikin/core/types.h"

namespace optikin::measure {

enum class MeasurementType {
  kTagCorner,         // an AprilTag corner
  kColourMarker,      // the centre of a mono-colour marker
  kCorrectionMarker,  // the centre of a wheel's white correction marker
  kFlow,              // a tread point tracked from the previous frame to this one
};

// "tag_corner", "colour_marker", "correction_marker", "flow" (the JSON spelling). Inline: the io
// layer reads and writes it without linking the image layer.
inline const char* TypeName(MeasurementType type) {
  switch (type) {
    case MeasurementType::kTagCorner:
      return "tag_corner";
    case MeasurementType::kColourMarker:
      return "colour_marker";
    case MeasurementType::kCorrectionMarker:
      return "correction_marker";
    case MeasurementType::kFlow:
      return "flow";
  }
  return "?";
}

struct Measurement {
  MeasurementType type = MeasurementType::kTagCorner;
  int link = -1;          // index into the rover model's links
  std::string link_name;  //
  std::string id;         // "<tag id>:<corner 0-3>", the marker's name, or "<wheel>:<track>"
  Vec3d p_in_link = Vec3d::Zero();  // the model point (tag corner, marker centre; flow: unused)
  Vec2d pixel = Vec2d::Zero();      // in this frame's image, OpenCV convention
  camera::BearingMeasurement obs;   // bearing in the camera frame and its tangent covariance
  // Tag corners: the cross-covariances E[d d_next^T] and E[d d_opposite^T] [rad^2] of this
  // corner's tangent error d with those of the tag's next corner (id "<tag id>:<k + 1 mod 4>")
  // and of the one across the tag ("<tag id>:<k + 2 mod 4>"), each in its own tangent basis.
  // The corners lie on fitted edges: an edge's angle error moves its two ends oppositely, and
  // an error common to the four edges moves all four corners out or in together
  // (docs/measurements.md, "Corners that share an edge"). Zero: independent.
  Mat2d cov_tangent_next = Mat2d::Zero();
  Mat2d cov_tangent_opposite = Mat2d::Zero();
  // Correction markers: the wheel angle the marker's position implies, in [0, 2 pi), and its
  // standard deviation [rad] (the estimator picks the 2 pi branch nearest its prediction).
  double wheel_angle = 0;
  double wheel_angle_sigma = 0;
  // Flow: the same tread point in the previous frame.
  Vec2d pixel_prev = Vec2d::Zero();
  Vec3d bearing_prev = Vec3d::UnitZ();
};

// Where the time of one Measure() call went [ms, wall clock]: for benchmarks and `optikin bench`.
struct MeasureTimes {
  double tags_ms = 0;        // tracking (or full-frame detection) of the AprilTags
  double colour_ms = 0;      // colour markers
  double treads_ms = 0;      // unrolling the four treads (shared by correction markers and flow)
  double correction_ms = 0;  // correction markers on the unrolled treads
  double flow_ms = 0;        // Lucas-Kanade on the unrolled treads
  double total_ms = 0;       // all of Measure(), the above included
};

struct FrameMeasurements {
  TimestampNs timestamp_ns = 0;
  // The frame the flow tracks start in (the previous frame the Measurer saw); 0 when there is
  // no flow. An estimator uses the flow only when it has an estimate for that frame.
  TimestampNs prev_timestamp_ns = 0;
  std::vector<Measurement> measurements;
  bool full_frame_tags = false;  // tags came from full-frame detection (start-up, recovery)
  int tags_rejected = 0;         // detections dropped: unknown id or far from the prediction
  // Tracked tags whose edges could not be fitted from the prediction, found by libapriltag in
  // their view instead (TagOptions::fit_edges).
  int tags_by_detector = 0;
  int markers_dropped = 0;  // colour markers seen but dropped (half shadow, partial)
  MeasureTimes times;       // not written to measurements files
};

}  // namespace optikin::measure

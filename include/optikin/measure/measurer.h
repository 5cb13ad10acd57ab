// The image layer: AprilTags (full frame, or tracked in small locally rectified views), colour
// markers, wheel correction markers and wheel flow, as bearings with covariance
// (docs/measurements.md). Images come in as plain RGB; OpenCV and libapriltag stay inside.
// Each kind has its own file under src/measure/; the Measurer runs them for one frame
// (docs/architecture.md).
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "optikin/camera/camera.h"
#include "optikin/core/image.h"
#include "optikin/kinematics/rover_model.h"
#include "optikin/measure/measurement.h"
#include "optikin/measure/options.h"
#include "optikin/measure/tag_noise.h"

namespace optikin::measure {

// A correction marker counts as seen when all of it is unoccluded and its face is within 70
// degrees of the line of sight (beyond, it is a sliver whose centroid says little). The detector
// and the renderer's truth use the same rule.
constexpr double kCorrectionMarkerMinCos = 0.34;

class Measurer {
 public:
  Measurer(const kinematics::RoverModel& rover, const camera::Camera& camera,
           const MeasureOptions& options = {});
  ~Measurer();
  Measurer(const Measurer&) = delete;
  Measurer& operator=(const Measurer&) = delete;

  // One frame. `predicted` (rover.num_states() values) is where the rover is expected to be:
  // the previous estimate, or the reference readings; it gates every detector and seeds the
  // flow. Null: full-frame tag detection only (start-up). `full_frame`: detect tags in the
  // whole image even with a prediction (recovery). Throws InputError for an image of the wrong
  // size; a black, saturated or empty scene gives an empty set.
  FrameMeasurements Measure(const Image& rgb, TimestampNs timestamp_ns, const double* predicted,
                            bool full_frame = false);

  // Forget the previous frame: the next frame has no flow.
  void Reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Where the tag corners and marker centres of `rover` project for a state: the model points
// that `Measure` reports, in the same schema, with a zero covariance. Points facing away from
// the camera or outside the image are left out; occlusion is not tested (the renderer does).
std::vector<Measurement> ProjectModelPoints(const kinematics::RoverModel& rover,
                                            const camera::Camera& camera, const double* state);

// A measurements file (io/measurements_io.h) names each measurement's link and model point; this
// attaches them to `rover`: the link index and the point in the link frame (tag corner, colour
// marker centre, correction marker centre). Measurements the rover does not have are dropped;
// returns how many were.
int BindToModel(const kinematics::RoverModel& rover, FrameMeasurements* frame);

}  // namespace optikin::measure

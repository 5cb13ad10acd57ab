// The image layer: AprilTags (full frame, or tracked in small locally rectified views), colour
// markers, wheel correction markers and wheel flow, as bearings with covariance
// (docs/measurements.md). Images come in as plain RGB; OpenCV and libapriltag stay inside.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "optikin/camera/camera.h"
#include "optikin/core/image.h"
#include "optikin/kinematics/rover_model.h"
#include "optikin/measure/measurement.h"

namespace optikin::measure {

// A correction marker counts as seen when all of it is unoccluded and its face is within 70
// degrees of the line of sight (beyond, it is a sliver whose centroid says little). The detector
// and the renderer's truth use the same rule.
constexpr double kCorrectionMarkerMinCos = 0.34;

struct MeasureOptions {
  // AprilTags.
  int full_frame_decimate = 2;   // libapriltag quad_decimate for full-frame detection
  double tag_view_margin = 0.6;  // rectified view half-width: (1 + margin) x the tag's extent
  // libapriltag quad_decimate in the rectified view. 1.5 finds the quads at 1/1.5 resolution
  // (corners still refined on the full view): the tags 1.6x faster, but corners 0.080 px RMS
  // instead of 0.076 and, on `dataset3`, axle heights biased by +0.008 mm (docs/measurements.md).
  double tag_view_decimate = 1.0;
  // Tracked tags: their edges fitted near the predicted ones and the code checked, no detector
  // (libapriltag runs in the view only when that fails). false: libapriltag in every view.
  bool tag_fit_edges = true;
  double tag_gate_px = 10;  // a tracked corner this far from its prediction is rejected
  // Corner noise floor in the rectified view's pixels: fitted edges (tag_fit_edges), and
  // libapriltag's corners (docs/measurements.md).
  double tag_sigma_floor_px = 0.02;
  double tag_sigma_detector_floor_px = 0.05;
  // How a tag's four corners err together (docs/measurements.md, "Corners that share an
  // edge"; they set each corner's cov_tangent_next and cov_tangent_opposite), for fitted edges
  // and for libapriltag's, measured on rendered frames:
  // - the correlation of an edge's two end corners across it (its angle error moves them
  //   oppositely); 0: independent;
  double tag_edge_ends_corr = -0.6;
  double tag_edge_ends_corr_detector = -0.35;
  // - the sd of an offset common to the four edges [view px] (the tag seen larger or smaller);
  double tag_edge_common_sigma_px = 0.002;
  double tag_edge_common_sigma_detector_px = 0.015;
  // (Rendered tags are also seen ~0.005 px further from the image centre than they are, in
  // every frame: common to all tags, that is the joint estimator's polar bias, not a term here.)
  double tag_sigma_full_frame_px = 0.4;  // corner sigma from full-frame (raw fisheye) detection
  // Colour markers.
  double colour_gate_px = 14;       // search window beyond the predicted marker outline
  double colour_chroma_tol = 0.10;  // chromaticity distance accepted as the marker's colour
  double shadow_ratio = 1.5;        // brightness ratio (p90/p10) inside a marker: half shadow
  // Correction markers.
  double correction_brightness = 2.0;  // marker brightness over the tread's median
  // The unrolled tread (correction markers and flow): image pixels per grid cell.
  double tread_px_per_cell = 1.0;  // 1.5: flow 2.1 ms instead of 3.2, residuals ~2x
  // Wheel flow.
  int flow_max_features = 80;  // per wheel
  int flow_window_px = 11;
  int flow_levels = 1;
  double flow_fb_px = 0.5;    // forward-backward consistency [unrolled tread cells, ~px]
  double flow_gate_px = 8.0;  // largest departure from the predicted motion [cells]
  bool tags = true, colour = true, correction = true, flow = true;
  // OpenCV's own thread pool: this layer works on small regions, where handing each call to a
  // pool costs more than it gains (parallelism belongs one level up: a frame per thread). The
  // Measurer sets cv::setNumThreads to this (process-wide); -1 leaves OpenCV's setting alone.
  int opencv_threads = 1;
  // 2: the tracked tags and the colour markers are measured on a second thread beside the
  // treads (the same measurements, in the same order, as with 1).
  int threads = 1;
};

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

// The noise of a tag's four corners (pixels of one image, in order around the tag) found as the
// intersections of its edges' fitted lines, edge j running from corner j to corner j + 1:
// - each end of an edge is off across it by `sigma_px`, the two ends of one edge with
//   correlation `ends_corr` (an angle error moves them oppositely), edges independent;
// - and all four edges are off outwards together by a common offset of sd `common_sigma_px`
//   (what blur and the edge finder leave in the tag's apparent size).
// Gives the 8 x 8 covariance [px^2] of (corner 0 x, y, corner 1 x, y, ...); for a square and
// no common term, each corner's block is (sigma_px^2 I) and corners across the tag are
// independent (docs/measurements.md, "Corners that share an edge"). False when two adjacent
// edges are within ~6 degrees of parallel.
bool TagCornerCovariance(const std::array<Vec2d, 4>& corners_px, double sigma_px, double ends_corr,
                         double common_sigma_px, Eigen::Matrix<double, 8, 8>* cov_px);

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

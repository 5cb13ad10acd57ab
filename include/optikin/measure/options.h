// What the image layer measures and how: one options struct per measurement kind, gathered in
// MeasureOptions (docs/measurements.md explains each figure; docs/architecture.md the kinds).
#pragma once

namespace optikin::measure {

// AprilTags: full-frame detection at start-up, tracked tags in small locally rectified views.
struct TagOptions {
  int full_frame_decimate = 2;  // libapriltag quad_decimate for full-frame detection
  // At start-up, tags missed at that decimation are looked for at full resolution, then in the
  // image upsampled this many times (1: not): world 6 of the randomised worlds has knuckle tags
  // with ~1 px cells that libapriltag finds only at 2.7x or more (docs/measurements.md).
  double start_upsample = 3.0;
  double view_margin = 0.6;  // rectified view half-width: (1 + margin) x the tag's extent
  // libapriltag quad_decimate in the rectified view. 1.5 finds the quads at 1/1.5 resolution
  // (corners still refined on the full view): the tags 1.6x faster, but corners 0.080 px RMS
  // instead of 0.076 and, on `dataset3`, axle heights biased by +0.008 mm (docs/measurements.md).
  double view_decimate = 1.0;
  // Tracked tags: their edges fitted near the predicted ones and the code checked, no detector
  // (libapriltag runs in the view only when that fails). false: libapriltag in every view.
  bool fit_edges = true;
  // A tracked tag whose code cells are narrower than this at the fisheye's resolution is seen
  // in a view upsampled to reach it (up to view_max_upsample times): libapriltag finds no quad
  // at ~1 px cells and decodes the same tag at 2x (docs/measurements.md). Its noise stays that
  // of the fisheye's pixels.
  double view_min_cell_px = 3.0;
  double view_max_upsample = 4.0;
  double gate_px = 10;  // a tracked corner this far from its prediction is rejected
  // Corner noise floor in the rectified view's pixels: fitted edges (fit_edges), and
  // libapriltag's corners (docs/measurements.md).
  double sigma_floor_px = 0.02;
  double sigma_detector_floor_px = 0.05;
  // How a tag's four corners err together (docs/measurements.md, "Corners that share an
  // edge"; they set each corner's cov_tangent_next and cov_tangent_opposite), for fitted edges
  // and for libapriltag's, measured on rendered frames:
  // - the correlation of an edge's two end corners across it (its angle error moves them
  //   oppositely); 0: independent;
  double edge_ends_corr = -0.6;
  double edge_ends_corr_detector = -0.35;
  // - the sd of an offset common to the four edges [view px] (the tag seen larger or smaller);
  double edge_common_sigma_px = 0.002;
  double edge_common_sigma_detector_px = 0.015;
  // (Rendered tags are also seen ~0.005 px further from the image centre than they are, in
  // every frame: common to all tags, that is the joint estimator's polar bias, not a term here.)
  double sigma_full_frame_px = 0.4;  // corner sigma from full-frame (raw fisheye) detection
  // An edge's extra sd where the code's cells across it are narrow [view px at 1.75 px cells;
  // NarrowCellSigma]: measured on the randomised worlds, where oblique tags' corners erred
  // 0.14-0.3 px RMS at 1.5-2.5 px cells, 0.07-0.09 at 2.5-3.5 (docs/measurements.md). 0: off.
  double narrow_cell_sigma_px = 0.25;
};

// Colour markers: discs of a known colour, found by chromaticity near their prediction.
struct ColourMarkerOptions {
  double gate_px = 14;        // search window beyond the predicted marker outline
  double chroma_tol = 0.10;   // chromaticity distance accepted as the marker's colour
  double shadow_ratio = 1.5;  // brightness ratio (p90/p10) inside a marker: half shadow
};

// The unrolled tread that the correction markers and the flow read.
struct TreadOptions {
  double px_per_cell = 1.0;  // image pixels per grid cell; 1.5: flow 2.1 ms instead of 3.2,
                             // residuals ~2x
};

// Correction markers: the bright patch on each wheel's tread that gives its absolute angle.
struct CorrectionMarkerOptions {
  double brightness = 2.0;  // marker brightness over the tread's median
  // A stripe across the whole tread: its edges' steps over the tread beside them (its rows
  // between must also stay above the steps' half levels, which grousers and texture do not).
  double stripe_brightness = 1.3;
};

// Wheel flow: Lucas-Kanade along the unrolled tread, frame to frame.
struct WheelFlowOptions {
  int max_features = 80;  // per wheel
  int window_px = 11;
  int levels = 1;
  double fb_px = 0.5;    // forward-backward consistency [unrolled tread cells, ~px]
  double gate_px = 8.0;  // largest departure from the predicted motion [cells]
};

struct MeasureOptions {
  TagOptions tag;
  ColourMarkerOptions colour_marker;
  TreadOptions tread;
  CorrectionMarkerOptions correction_marker;
  WheelFlowOptions wheel_flow;
  // Which kinds run.
  bool tags = true, colour = true, correction = true, flow = true;
  // OpenCV's own thread pool: this layer works on small regions, where handing each call to a
  // pool costs more than it gains (parallelism belongs one level up: a frame per thread). The
  // Measurer sets cv::setNumThreads to this (process-wide); -1 leaves OpenCV's setting alone.
  int opencv_threads = 1;
  // 2: the tracked tags and the colour markers are measured on a second thread beside the
  // treads (the same measurements, in the same order, as with 1).
  int threads = 1;
};

}  // namespace optikin::measure

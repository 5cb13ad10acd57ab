// The per-frame joint estimator (docs/estimation.md): one Ceres problem per camera frame that
// solves every joint of the rover together from all of the frame's measurements, as whitened
// tangent-plane residuals on the unit sphere, with a temporal prior from the previous frame, and
// returns the state's full covariance.
//
// The problem has two parameter blocks: this frame's state x and the previous frame's state
// x_prev. x_prev carries the previous estimate as a Gaussian prior N(x_hat_prev, P_prev); a
// process residual ties x to x_prev (constant-velocity prediction, documented process noise);
// flow tracks tie the wheel angles of both. The covariance of x is then the marginal of that
// lag-one smoother: a wheel angle integrated from flow has a variance that grows from frame to
// frame until a correction marker pins it.
#pragma once

#include <memory>
#include <vector>

#include "optikin/estimate/estimate.h"
#include "optikin/estimate/sequential_estimator.h"
#include "optikin/measure/measurement.h"

namespace optikin::estimate {

struct JointOptions {
  // Process noise: the standard deviation of a joint's departure from the constant-velocity
  // prediction over a frame is rate_sigma * dt.
  double angle_rate_sigma = 0.5;    // [rad/s] revolute joints other than wheels (roll, steering)
  double length_rate_sigma = 0.05;  // [m/s] prismatic joints (axle height)
  double wheel_rate_sigma = 0.3;    // [rad/s] wheel joints (~4.5 rad/s^2 over a 0.1 s frame)
  // Until a joint's velocity is known (after a start: two observed frames in a row), the
  // prediction holds it still and the process noise is the largest rate expected instead.
  double max_angle_rate = 1.0;   // [rad/s]
  double max_length_rate = 0.1;  // [m/s]
  double max_wheel_rate = 6.0;   // [rad/s] (0.66 m/s on 0.11 m wheels)
  // A wheel's flow is used only if the rotation its tracks imply (their median, projected on
  // the cylinder) lies within this many process sigmas of the predicted one, or within
  // flow_gate_min [rad]: tracks that all locked onto a neighbouring grouser agree with each
  // other, so the robust loss alone cannot reject them.
  double flow_gate_sigmas = 5.0;
  double flow_gate_min = 0.03;
  // The wheels against each other (wheel_consensus.h): a wheel's flow a whole number of its
  // tread's grouser spacings off the rotation the other wheels imply for it (within a fifth of
  // a spacing and a tenth of that rotation) is a lock onto the pattern at another shift, and
  // the others move it; a flow within this share of a spacing of theirs is kept whatever the
  // prediction says (a speed learnt from a lock). Treads without grousers: not checked.
  bool wheel_consensus = true;
  double wheel_consensus_period_share = 0.35;
  // The prior when starting afresh (around the sequential method's single-frame geometry, or
  // the coarse search's start).
  double initial_angle_sigma = 0.3;    // [rad]
  double initial_length_sigma = 0.03;  // [m]
  double initial_wheel_sigma = kPi;    // [rad]: unknown until a correction marker is seen
  // Cauchy loss scales, in whitened units (standard deviations); 0: plain least squares. Tag
  // corners are solved plainly first and, when one of them is then 5 sd off, again with this
  // loss on each corner's innovation given the tag's corners before it (costs.h,
  // CorrelatedPoints): a tag fitted off its edges (a shadow, a plate's rim beside them) weighs
  // little against the others (docs/estimation.md, "A tag that disagrees").
  double tag_robust_scale = 3.0;
  double colour_robust_scale = 3.0;
  double correction_robust_scale = 3.0;
  double flow_robust_scale = 3.0;
  // A wheel whose correction markers disagree with a confident prediction (beyond 3 sigma of
  // the two) in this many passes of its marker in a row, each implying the same correction
  // (within 3 sigma of the two markers plus correction_reanchor_tolerance), is re-anchored:
  // its prior variance becomes that of a wheel not known yet, and the marker sets its angle.
  // Markers that keep disagreeing are evidence against the estimate: without this, an angle
  // that went wrong with a small sigma refuses every later marker (docs/estimation.md,
  // "Re-anchoring a wheel"). A pass is a sighting half a turn or more after the last. 0: never.
  int correction_reanchor_passes = 2;
  double correction_reanchor_tolerance = 0.05;  // [rad] the flow's drift between two passes
  bool use_tags = true, use_colour = true, use_correction = true, use_flow = true;
  // The frame's polar bias: the standard deviation [rad] of an angle by which every tag corner
  // of a frame may be seen further from the optical axis than it is, solved for in each frame
  // as a nuisance parameter with this prior and marginalised out of the state's covariance
  // (docs/estimation.md). Rendered tags are seen 0.005 px (1.7e-5 rad) further out; 1e-5
  // covers that in the heights, 2e-5 overstates them (measured on dataset3). 0: none.
  double tag_polar_bias_sigma = 1e-5;
  // Flow tracks used per wheel and frame, spread over those measured (0: all). Each track
  // costs solve time; beyond ~20 the wheel angle gains little (their errors share the tread's
  // departure from the cylinder model).
  int max_flow_tracks_per_wheel = 20;
  // A wheel with fewer flow tracks than this in a frame gets none: too few to outvote a wrong
  // one (a neighbouring grouser), and the prediction carries the wheel instead.
  int min_flow_tracks_per_wheel = 5;
  int max_iterations = 30;
  // A joint is reported unobserved when this frame's measurements shrink neither its variance
  // nor that of its motion since the previous frame by this fraction of the prior's.
  double observed_min_reduction = 0.1;
  // Compute the covariance with ceres::Covariance (DENSE_SVD) every frame instead of inverting
  // J^T J directly (the same matrix; ~10x slower, kept for cross-checks).
  bool covariance_with_ceres = false;
  // Per frame, the marker points' and the flow's residuals are checked against their noise
  // models: a group whose chi-square per degree of freedom lies beyond chance (3 sigma of its
  // spread) has its information divided by that ratio (FrameStatus::variance_factor_*), so a
  // noise model too hopeful for these images does not report a sigma the data do not support.
  bool chi2_inflation = true;
  // A solve whose final cost per residual exceeds this is taken as diverged.
  double max_cost_per_residual = 100;
};

class JointEstimator {
 public:
  // Starts from the sequential method's single-frame geometry where it can place the rover, and
  // searches for what it cannot (a grid per joint, from rest): any marker layout the kinematics
  // allows, knuckle-only steering included. Throws UnsupportedError for a rover with more state
  // joints than kMaxStates.
  explicit JointEstimator(const kinematics::RoverModel& rover, const JointOptions& options = {});
  ~JointEstimator();
  JointEstimator(const JointEstimator&) = delete;
  JointEstimator& operator=(const JointEstimator&) = delete;

  // One frame, its measurements bound to this rover (measure::BindToModel). Frames come in
  // time order. When the solve fails the estimate has status.estimated = false and the next
  // frame starts afresh.
  StateEstimate Estimate(const measure::FrameMeasurements& frame);
  // Where the next frame at time t is expected: the last estimate moved on by its velocity.
  // False before the first estimate.
  bool Predict(TimestampNs t, Eigen::VectorXd* state) const;
  void Reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace optikin::estimate

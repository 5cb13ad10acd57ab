// What an estimator says about one camera frame: the joint state, its covariance, which joints
// the frame's measurements constrained, and how the solve went (docs/estimation.md).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "optikin/core/types.h"

namespace optikin::estimate {

struct FrameStatus {
  bool estimated = false;      // the frame has an estimate (else the state is empty)
  bool converged = false;      // the solver reached its tolerances
  bool initialised = false;    // started afresh: first frame, or after a gap or a failure
  bool frame_dropped = false;  // more than 1.5 nominal frame periods since the previous frame
  bool covariance_ok = false;  // the covariance was computed (else it is the prior's)
  bool at_limit = false;       // a joint ended on one of its limits
  int iterations = 0;
  double final_cost = 0;  // 1/2 sum of squared whitened (robustified) residuals
  int num_residuals = 0;
  double solve_ms = 0, covariance_ms = 0;  // wall time of the solve and of the covariance
  // Measurements used, by MeasurementType (tag corners, colour, correction markers, flow).
  std::array<int, 4> used = {0, 0, 0, 0};
  int flow_wheels_rejected = 0;  // wheels whose flow disagreed with the prediction (gated out)
  // Of those, wheels whose flow disagreed with the other wheels' (JointOptions::wheel_consensus):
  // moved by the others this frame.
  int flow_wheels_against_others = 0;
  // Wheels whose angle was re-anchored on their correction marker in this frame, after it had
  // disagreed with the estimate pass after pass (JointOptions::correction_reanchor_passes).
  int wheels_reanchored = 0;
  // The consistency check (JointOptions::chi2_inflation): what the marker points' and the
  // flow's information was divided by, their chi-square per degree of freedom when beyond
  // chance; 1 when within it.
  double variance_factor_points = 1, variance_factor_flow = 1;
  std::string message;  // why there is no estimate, or what went wrong; empty when all is well
};

struct StateEstimate {
  TimestampNs timestamp_ns = 0;
  Eigen::VectorXd state;       // the rover's state vector (rad, m); wheel angles unwrapped
  Eigen::MatrixXd covariance;  // of `state`, in its order
  // Per state: false when no measurement of this frame constrained it or its motion since the
  // previous frame (it is carried by the prediction; its variance is the prior's, grown by the
  // process noise). A wheel whose absolute angle is not known yet but whose flow is seen is
  // observed, with a large variance.
  std::vector<bool> observed;
  FrameStatus status;
  // The previous frame's state as this frame's problem solved it again (that problem is a
  // lag-one smoother), its covariance and its covariance with `state`, all given the frames up
  // to this one: what the fixed-lag smoother (smoother.h) carries back. Empty at a start and
  // from an estimator that does not form them (the sequential method).
  TimestampNs previous_timestamp_ns = 0;
  Eigen::VectorXd previous_state;
  Eigen::MatrixXd previous_covariance;        // Cov(previous_state)
  Eigen::MatrixXd previous_cross_covariance;  // Cov(previous_state, state)
  // Per state: the tie between the two is a measured motion that could be checked, not the
  // prediction's guess. False for a state carried by the prediction, and for a wheel whose speed
  // was not known yet: its flow may have locked onto the tread's pattern at the wrong shift with
  // nothing to refuse it (harmless going forward, where the angle is not known yet either).
  std::vector<bool> previous_tied;

  // sqrt of the covariance's diagonal (NaN for a negative variance). Inline: the io layer writes
  // it without linking the estimators.
  double sigma(int i) const {
    const double v = covariance(i, i);
    return v >= 0 ? std::sqrt(v) : std::numeric_limits<double>::quiet_NaN();
  }
};

}  // namespace optikin::estimate

// Re-anchoring a wheel on its correction markers (docs/estimation.md, "Re-anchoring a wheel").
// The joint estimator weighs a correction marker against its prediction; once a wheel's angle
// has gone wrong with a small sigma (a mis-seen marker pinned it, the flow locked onto the
// tread's pattern at the wrong shift), every later marker disagrees by more than its robust
// loss lets through and the error stays for good. Markers that keep disagreeing, pass after
// pass of the marker and each implying the same correction, are evidence against the estimate:
// this says when to restart the wheel from its marker. Private to src/estimate/.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <map>
#include <vector>

#include "optikin/estimate/joint_estimator.h"
#include "optikin/kinematics/rover_model.h"
#include "optikin/measure/measurement.h"

namespace optikin::estimate {

// Whether a correction marker agrees with the prediction: the prediction is not confident
// (sd_pred > 0.2 rad), or the marker's `correction` to it [rad] lies within 3 sigma of the two.
// The joint estimator takes such a marker's branch; WheelAnchors counts the others.
inline bool CorrectionAgrees(double sd_pred, double correction, double marker_sigma) {
  return sd_pred > 0.2 || std::abs(correction) < 3 * std::hypot(sd_pred, marker_sigma);
}

class WheelAnchors {
 public:
  // `rover` must outlive it; the options' correction_reanchor_passes (0: never) and
  // correction_reanchor_tolerance apply.
  WheelAnchors(const kinematics::RoverModel& rover, const JointOptions& options);

  // The wheel states to restart from their marker in this frame, from its correction markers
  // (on the wheel links of `wheel_joint_of_link`: link -> its wheel joint) against the predicted
  // state and its standard deviation per state. A marker that agrees (CorrectionAgrees) ends
  // its wheel's run of disagreements; one that disagrees in a new pass of
  // the marker (the wheel predicted half a turn on since the last pass began) continues the run
  // when it implies the same correction as the last pass did, within 3 sigma of the two
  // markers plus the tolerance, and starts a new run otherwise. A run of
  // correction_reanchor_passes passes restarts the wheel (and ends the run).
  std::vector<int> Update(const measure::FrameMeasurements& frame,
                          const std::map<int, int>& wheel_joint_of_link,
                          const Eigen::VectorXd& predicted, const Eigen::VectorXd& sd_pred);

  // Forget every run (the estimator starts afresh).
  void Reset();

 private:
  struct Run {
    int passes = 0;      // passes in a row whose markers disagreed, each like the one before
    double offset = 0;   // the latest marker's correction to the prediction [rad], in (-pi, pi]
    double sigma = 0;    // that marker's angle sigma [rad]
    double pass_at = 0;  // the predicted angle when this pass began
  };
  const kinematics::RoverModel& rover_;
  int passes_needed_;
  double tolerance_;
  bool use_correction_;
  std::vector<Run> runs_;  // per state
};

}  // namespace optikin::estimate

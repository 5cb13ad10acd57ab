// The CMU poster's method, done as well as it can be done (docs/estimation.md): joints solved
// one stage at a time by ray-plane intersection. Each marker ray is intersected with the plane
// its marker moves in; the points of a link then give that link's new joints (an axle's roll and
// height, then a steering linkage's angle) by a small weighted fit. A steering joint seen only
// through its Ackermann knuckles is placed the same way: each knuckle's markers meet the plane of
// its kingpin, and the fit goes through the Ackermann functions (both knuckles in one stage).
// Wheel rotation comes from the
// flow tracks projected onto the wheel cylinder in both frames (arc -> angle, robust mean), and a
// correction marker resets a wheel's angle. Same measurements as the joint method.
#pragma once

#include <vector>

#include "optikin/estimate/estimate.h"
#include "optikin/estimate/kinematics_jacobian.h"
#include "optikin/measure/measurement.h"

namespace optikin::estimate {

struct SequentialOptions {
  double wheel_rate_sigma = 2.0;     // [rad/s] wheel speed change over a frame without flow
  double initial_wheel_sigma = kPi;  // [rad] before the first correction marker
  double outlier_mads = 3.0;         // flow tracks this many MADs from the median are dropped
  // [rad] The least sd of a wheel's rotation from one frame's flow. The tracks' spread / n
  // alone is ~2.5x too small: their errors share the tread's departure from the cylinder and
  // the frame's axle and steering (measured on dataset3: 4.2-5.5e-4 rad per step).
  double flow_step_sigma_floor = 4e-4;
  double min_plane_cos = 0.05;  // rays closer than this to a marker's plane are not used
};

class SequentialEstimator {
 public:
  // Throws UnsupportedError naming a state joint the method cannot place (no markers beyond it,
  // markers that do not move in one plane, a wheel not spinning about its tread's axis).
  explicit SequentialEstimator(const kinematics::RoverModel& rover,
                               const SequentialOptions& options = {});

  // One frame (its measurements bound to this rover: measure::BindToModel). Frames come in time
  // order.
  StateEstimate Estimate(const measure::FrameMeasurements& frame);
  void Reset();

  // The single-frame part: every stage with enough markers, starting from `state` (the stages
  // without keep their values). Returns, per state, whether this frame determined it; `cov`
  // (optional) receives the stages' covariances (other entries zero).
  std::vector<bool> Geometry(const measure::FrameMeasurements& frame, Eigen::VectorXd* state,
                             Eigen::MatrixXd* cov = nullptr) const;

 private:
  struct StageLink {
    int link;         // a link whose markers fix the stage
    int plane_joint;  // the revolute joint whose axis is its markers' plane's normal (a mimic
                      // for an Ackermann knuckle: its state is the steering joint's)
  };
  struct Stage {
    std::vector<StageLink> links;
    std::vector<int> states;  // the states the stage solves, ascending
  };
  struct Wheel {
    int joint, link, state;
    double radius, axis_sign;  // the joint axis is axis_sign * x
  };

  const kinematics::RoverModel& rover_;
  SequentialOptions options_;
  std::vector<Stage> stages_;
  std::vector<Wheel> wheels_;
  bool have_prev_ = false;
  StateEstimate prev_;
  Eigen::VectorXd wheel_rate_;  // per state, [rad/s]
  TimestampNs nominal_period_ns_ = 0;
};

}  // namespace optikin::estimate

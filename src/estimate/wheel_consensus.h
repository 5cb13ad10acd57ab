// What the wheels' flow says, wheel by wheel and all together: the rotation each wheel's tracks
// imply between two frames, and the rotation the other wheels imply for it. Wheels roll on one
// ground: under a rigid planar motion of the mount without side slip each wheel's rolling speed
// is a known multiple of one body speed, fixed by where the wheels are and where they point
// (the knuckles' steering). A wheel whose tracks locked onto the tread's pattern a grouser off
// agrees with its own prediction (its speed was learnt from that lock) but not with the others.
// docs/estimation.md, "Wheels against the others".
#pragma once

#include <map>
#include <utility>
#include <vector>

#include "optikin/estimate/costs.h"
#include "optikin/estimate/kinematics_jacobian.h"
#include "optikin/kinematics/rover_model.h"

namespace optikin::estimate {

// Per wheel joint (key of `tracks`) with at least `min_tracks` tracks: the median angle [rad,
// the joint's sense] they imply, each previous ray meeting the cylinder at `at_prev`, this
// frame's at `at_guess`. Wheels with fewer, or no usable track, are left out.
std::map<int, double> ImpliedRotations(const kinematics::RoverModel& rover,
                                       const KinematicsJacobian& at_prev,
                                       const KinematicsJacobian& at_guess,
                                       const std::map<int, std::vector<FlowObservation>>& tracks,
                                       int min_tracks);

// Per wheel joint of `implied`: the rotation the other wheels' imply for it (leave one out: the
// median body speed over the others, each wheel's rolling speed divided by its share of it),
// when at least two others roll at a share of at least a fifth of the largest. Ground plane:
// the mount's xy plane; wheel positions and headings at `at_guess`. A wheel turns in the world
// by its rolling; its joint by that less what its parent link turned about the axle from
// `at_prev` to `at_guess` (a bogie or a rocker pitching over a rock).
std::map<int, double> ConsensusRotations(const kinematics::RoverModel& rover,
                                         const KinematicsJacobian& at_prev,
                                         const KinematicsJacobian& at_guess,
                                         const std::map<int, double>& implied);

// The rover's acceleration over a frame as its wheels show it: the sum of the speeds `after`
// over that `before` of the states `measured` marks (wheels whose speed was measured in both
// frames), within 0.5-2; 1 when they were nearly still (under 0.1 rad/s together). The wheels
// carried by the prediction follow it: they roll on the same ground, and steering changes their
// ratios slowly. A wheel whose speed was not known before (0, a start) would make the rover seem
// to accelerate (world 18 of the randomised worlds: a carried wheel's speed doubled, 0.31 rad
// off two frames on with a sd of 0.04).
double AccelerationRatio(const std::vector<bool>& measured, const Eigen::VectorXd& before,
                         const Eigen::VectorXd& after);

// Per wheel joint of `implied`: whether its rotation agrees with the one the others imply
// (`others`: within `period_share` of the tread's pattern, a grouser spacing, and at least
// `min_gate` [rad]) and whether it is against them (a whole number of spacings off, within a
// fifth of a spacing and a tenth of their rotation: a lock onto the pattern at another shift; or
// turning by under a quarter of their rotation while they turn by 3 min_gate or more: a lock
// onto something standing still on the tread; a wheel slipping against the others is neither).
// Both false for every wheel unless at least two agree: when most disagree (a turn of more than
// a spacing a frame, where every wheel's search is in doubt) they cannot say.
std::map<int, std::pair<bool, bool>> ConsensusVerdicts(const kinematics::RoverModel& rover,
                                                       const std::map<int, double>& implied,
                                                       const std::map<int, double>& others,
                                                       double period_share, double min_gate);

}  // namespace optikin::estimate

// A start for the per-frame problem when nothing better is known: the sequential method cannot
// place the rover (a steering joint seen only through its knuckles on an axle without markers of
// its own), or could not this frame. docs/estimation.md, "Starting without the sequential method".
#pragma once

#include <ceres/problem.h>

#include <Eigen/Core>
#include <vector>
#include "optikin/core/types.h"
#include "optikin/kinematics/rover_model.h"

namespace optikin::estimate {

// Each state of `search` in turn is held at every value of a 13-point grid over [lower, upper]
// (+-pi when unlimited) while a short solve (8 iterations) fits the others, the `held` states
// fixed; the start of least cost is kept in *x. A grid on one angle with the others fitted finds
// the basin where a grid on each alone does not (an axle's roll and a knuckle's angle move its
// tags alike). `problem` has *x as a parameter block, without bounds or a manifold.
void CoarseSearch(ceres::Problem* problem, Eigen::VectorXd* x, const std::vector<int>& search,
                  const std::vector<int>& held, const std::vector<double>& lower,
                  const std::vector<double>& upper);

// The angle of wheel state `s` (its link `link`) that puts the wheel's point `p_in_link` (a
// correction marker's centre) on `bearing` (camera frame) with the other states at `x`: the ray
// met with the wheel's cylinder gives how far round the point is; of the two ways round, the
// one whose point then lands nearer the bearing. False when the ray misses the cylinder.
bool WheelAngleFromMarker(const kinematics::RoverModel& rover, const Eigen::VectorXd& x, int s,
                          int link, const Vec3d& bearing, const Vec3d& p_in_link, double* angle);

}  // namespace optikin::estimate

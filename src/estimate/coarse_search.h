// A start for the per-frame problem when nothing better is known: the sequential method cannot
// place the rover (a steering joint seen only through its knuckles on an axle without markers of
// its own), or could not this frame. docs/estimation.md, "Starting without the sequential method".
#pragma once

#include <ceres/problem.h>

#include <Eigen/Core>
#include <vector>

namespace optikin::estimate {

// Each state of `search` in turn is held at every value of a 13-point grid over [lower, upper]
// (+-pi when unlimited) while a short solve (8 iterations) fits the others, the `held` states
// fixed; the start of least cost is kept in *x. A grid on one angle with the others fitted finds
// the basin where a grid on each alone does not (an axle's roll and a knuckle's angle move its
// tags alike). `problem` has *x as a parameter block, without bounds or a manifold.
void CoarseSearch(ceres::Problem* problem, Eigen::VectorXd* x, const std::vector<int>& search,
                  const std::vector<int>& held, const std::vector<double>& lower,
                  const std::vector<double>& upper);

}  // namespace optikin::estimate

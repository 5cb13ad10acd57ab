// The per-frame problem solved within the joint limits, at the cost of an unbounded solve when
// the limits do not bind, and the test of whether its solution is an estimate at all
// (docs/estimation.md).
#pragma once

#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace optikin::estimate {

// Solves `problem` for its state blocks `x` and `x_prev` (x_prev may be a block of no residual;
// both are restored for the bounded retry) with at most `max_iterations`, x within
// [lower, upper] per state. With bounds, Ceres' trust region projects every step and
// line-searches along it, evaluating each Jacobian twice: 1.5x the solve time, while the limits
// rarely bind. So the solve runs without them first, and a solution inside the limits is the
// bounded problem's solution too. It is redone from the same start with the limits as bounds
// when the solution is outside them, and also as soon as a step is rejected: the start was far
// from the solution (a start, a wheel whose speed is not known yet), and there the bounded
// solver's line search finds it in a third of the iterations. `at_limit` is set when the
// bounded solution lies on a limit.
ceres::Solver::Summary SolveWithinLimits(ceres::Problem* problem, Eigen::VectorXd* x,
                                         Eigen::VectorXd* x_prev, const std::vector<double>& lower,
                                         const std::vector<double>& upper, int max_iterations,
                                         bool* at_limit);

// The largest squared whitened residual of a marker point without a robust loss (tag corners;
// LinkBearingsCost's) at the problem's current parameters. A frame is solved in plain least
// squares first, cheaply (three iterations where the Cauchy loss takes eight), and again with
// its tags robust (LinkBearingsCost::RobustifyPlainPoints) only when one of their corners lies
// far beyond its noise.
double LargestPlainResidual(ceres::Problem* problem);

// Why the solve of `problem` (its state `x`, as `summary` reports it) is no estimate, or empty:
// the solver failed; the state or cost is not finite; the cost per residual is over
// `max_cost_per_residual`; or most of the marker points (LinkBearingsCost's, with a robust
// loss; 8 or more) lie beyond 10 of their robust scales from the solution, where their Cauchy
// weight is under 1%: robust losses keep a frame whose markers all disagree from costing much,
// and its prior alone then solved it.
std::string SolveFailure(const ceres::Solver::Summary& summary, const Eigen::VectorXd& x,
                         double max_cost_per_residual, ceres::Problem* problem);

}  // namespace optikin::estimate

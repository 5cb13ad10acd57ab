#include "bounded_solve.h"

#include <algorithm>
#include <cmath>

#include "optikin/estimate/costs.h"

namespace optikin::estimate {

namespace {

// Ends a solve at its first rejected step.
class StopAtRejectedStep : public ceres::IterationCallback {
 public:
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    return summary.iteration > 0 && !summary.step_is_successful ? ceres::SOLVER_ABORT
                                                                : ceres::SOLVER_CONTINUE;
  }
};

}  // namespace

ceres::Solver::Summary SolveWithinLimits(ceres::Problem* problem, Eigen::VectorXd* x,
                                         Eigen::VectorXd* x_prev, const std::vector<double>& lower,
                                         const std::vector<double>& upper, int max_iterations,
                                         bool* at_limit) {
  const int n = int(x->size());
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = 1e-6;
  so.gradient_tolerance = 1e-12;
  so.parameter_tolerance = 1e-8;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  // The start is the prediction, near the solution: let the first steps be Gauss-Newton.
  so.initial_trust_region_radius = 1e8;
  ceres::Solver::Summary summary;
  const Eigen::VectorXd x_start = *x, x_prev_start = *x_prev;
  StopAtRejectedStep stop_at_rejected_step;
  so.callbacks.push_back(&stop_at_rejected_step);
  ceres::Solve(so, problem, &summary);
  so.callbacks.clear();
  bool outside = summary.termination_type == ceres::USER_FAILURE;
  for (int s = 0; s < n; ++s)
    outside = outside || (*x)[s] < lower[std::size_t(s)] || (*x)[s] > upper[std::size_t(s)];
  if (outside) {
    *x = x_start;
    *x_prev = x_prev_start;
    for (int s = 0; s < n; ++s) {
      if (std::isfinite(lower[std::size_t(s)]))
        problem->SetParameterLowerBound(x->data(), s, lower[std::size_t(s)]);
      if (std::isfinite(upper[std::size_t(s)]))
        problem->SetParameterUpperBound(x->data(), s, upper[std::size_t(s)]);
    }
    ceres::Solve(so, problem, &summary);
    for (int s = 0; s < n; ++s)
      *at_limit = *at_limit || (*x)[s] <= lower[std::size_t(s)] || (*x)[s] >= upper[std::size_t(s)];
  }
  return summary;
}

namespace {

// Calls fn(point, squared residual) for every marker point of the problem (LinkBearingsCost's)
// at its current parameters: the point's two residual rows, whitened and through its robust
// loss as Evaluate has them.
template <typename Fn>
void ForEachPointResidual(ceres::Problem* problem, Fn&& fn) {
  std::vector<ceres::ResidualBlockId> ids;
  problem->GetResidualBlocks(&ids);
  std::vector<double> r;
  for (const ceres::ResidualBlockId id : ids) {
    const auto* f =
        dynamic_cast<const LinkBearingsCost*>(problem->GetCostFunctionForResidualBlock(id));
    if (!f) continue;
    r.resize(std::size_t(f->num_residuals()));
    if (!problem->EvaluateResidualBlock(id, false, nullptr, r.data(), nullptr)) continue;
    for (std::size_t i = 0; i < f->points().size() && 2 * i + 1 < r.size(); ++i)
      fn(f->points()[i], r[2 * i] * r[2 * i] + r[2 * i + 1] * r[2 * i + 1]);
  }
}

// How many of the problem's marker points with a robust loss lie beyond `scales` of their
// robust scale at the solution; `*points`: how many were looked at.
int FarOutliers(ceres::Problem* problem, double scales, int* points) {
  int far = 0;
  *points = 0;
  ForEachPointResidual(problem, [&](const PointObservation& o, double r2) {
    const double c = o.robust_scale;
    if (!(c > 0)) return;
    ++*points;
    // The residual through the Cauchy loss: |r|^2 = c^2 log(1 + s / c^2), s the point's
    // squared whitened error; s > (scales c)^2 where |r|^2 > c^2 log(1 + scales^2).
    if (r2 > c * c * std::log1p(scales * scales)) ++far;
  });
  return far;
}

}  // namespace

double LargestPlainResidual(ceres::Problem* problem) {
  double largest = 0;
  ForEachPointResidual(problem, [&](const PointObservation& o, double r2) {
    if (o.robust_scale == 0) largest = std::max(largest, r2);
  });
  return largest;
}

std::string SolveFailure(const ceres::Solver::Summary& summary, const Eigen::VectorXd& x,
                         double max_cost_per_residual, ceres::Problem* problem) {
  constexpr double kFarScales = 10;
  const int residuals = summary.num_residuals_reduced;
  if (!summary.IsSolutionUsable()) return "solver failed: " + summary.message;
  if (!x.allFinite() || !std::isfinite(summary.final_cost))
    return "solver diverged: the state is not finite";
  if (summary.final_cost > max_cost_per_residual * std::max(1, residuals))
    return "solver diverged: cost " + std::to_string(summary.final_cost) + " for " +
           std::to_string(residuals) + " residuals";
  int looked_at = 0;
  const int far = FarOutliers(problem, kFarScales, &looked_at);
  if (looked_at >= 8 && 2 * far > looked_at)
    return "solver diverged: " + std::to_string(far) + " of " + std::to_string(looked_at) +
           " marker points beyond " + std::to_string(int(kFarScales)) +
           " robust scales of the solution";
  return "";
}

}  // namespace optikin::estimate

#include "bounded_solve.h"

#include <cmath>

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

}  // namespace optikin::estimate

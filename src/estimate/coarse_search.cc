#include "coarse_search.h"

#include <ceres/manifold.h>
#include <ceres/solver.h>

#include <cmath>

#include "optikin/core/types.h"

namespace optikin::estimate {

void CoarseSearch(ceres::Problem* problem, Eigen::VectorXd* x, const std::vector<int>& search,
                  const std::vector<int>& held, const std::vector<double>& lower,
                  const std::vector<double>& upper) {
  if (search.empty()) return;
  const int n = int(x->size());
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = 8;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  const auto cost = [&] {
    double c = 0;
    return problem->Evaluate(ceres::Problem::EvaluateOptions(), &c, nullptr, nullptr, nullptr)
               ? c
               : HUGE_VAL;
  };
  constexpr int kSteps = 13;
  double best = cost();
  Eigen::VectorXd best_x = *x;
  for (const int s : search) {
    std::vector<int> fixed = held;
    fixed.push_back(s);
    // The problem does not own it (Problem::Options::manifold_ownership); cleared below.
    ceres::SubsetManifold hold(n, fixed);
    problem->SetManifold(x->data(), &hold);
    const double lo = std::isfinite(lower[std::size_t(s)]) ? lower[std::size_t(s)] : -kPi;
    const double hi = std::isfinite(upper[std::size_t(s)]) ? upper[std::size_t(s)] : kPi;
    const Eigen::VectorXd from = best_x;
    for (int i = 0; i < kSteps; ++i) {
      *x = from;
      (*x)[s] = lo + (hi - lo) * i / (kSteps - 1);
      ceres::Solver::Summary summary;
      ceres::Solve(so, problem, &summary);
      const double c = cost();
      if (c < best && x->allFinite()) {
        best = c;
        best_x = *x;
      }
    }
    problem->SetManifold(x->data(), nullptr);
  }
  *x = best_x;
}

}  // namespace optikin::estimate

#include "coarse_search.h"

#include <ceres/manifold.h>
#include <ceres/solver.h>

#include <algorithm>
#include <cmath>

#include "optikin/core/types.h"
#include "optikin/estimate/costs.h"
#include "optikin/estimate/kinematics_jacobian.h"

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

bool WheelAngleFromMarker(const kinematics::RoverModel& rover, const Eigen::VectorXd& x, int s,
                          int link, const Vec3d& bearing, const Vec3d& p_in_link, double* angle) {
  KinematicsJacobian at(rover);
  at.Update(x.data());
  Vec3d p;
  if (!RayCylinder(rover.cam_from_mount * at.mount_from_link(link), bearing,
                   rover.links[std::size_t(link)].wheel->radius, &p))
    return false;
  const double turn = std::atan2(p[2], p[1]) - std::atan2(p_in_link[2], p_in_link[1]);
  double best_err = 1e9;
  for (const double sign : {1.0, -1.0}) {
    Eigen::VectorXd trial = x;
    trial[s] = x[s] + sign * turn;
    at.Update(trial.data());
    const Vec3d ray = (rover.cam_from_mount * at.mount_from_link(link) * p_in_link).normalized();
    const double err = std::acos(std::clamp(ray.dot(bearing), -1.0, 1.0));
    if (err < best_err) {
      best_err = err;
      *angle = trial[s];
    }
  }
  return true;
}

}  // namespace optikin::estimate

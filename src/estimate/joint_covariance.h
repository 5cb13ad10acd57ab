// The covariance of a frame's state in the per-frame problem: the marginal over the previous
// frame's state and the frame's polar bias of the inverse of JᵀJ of the whitened, robustified
// residuals at the solution, after the consistency check (docs/estimation.md, "Covariance").
#pragma once

#include <ceres/problem.h>

#include <Eigen/Core>

namespace optikin::estimate {

struct StateCovarianceInput {
  int n = 0;                     // states
  double* x = nullptr;           // this frame's state block (n)
  double* x_prev = nullptr;      // the previous frame's (n), null at a start
  double* polar_bias = nullptr;  // the frame's polar bias (1), null when it has none
  bool with_ceres = false;       // ceres::Covariance (dense SVD) instead of JᵀJ inverted here
  // Divide a group's information (marker points: LinkBearingsCost; flow: WheelFlowCost) by its
  // chi-square per degree of freedom when that lies beyond 3 sigma of its spread.
  bool chi2_inflation = true;
};

struct StateCovarianceResult {
  Eigen::MatrixXd x;     // n x n
  Eigen::MatrixXd full;  // over (x, x_prev[, bias]) when formed here (empty from ceres)
  double factor_points = 1, factor_flow = 1;
};

// L with L^T L = P^-1 (P = U U^T, L = U^-1): the whitening of a Gaussian prior of covariance P,
// with a tiny ridge if P is not numerically positive.
Eigen::MatrixXd SqrtInformation(const Eigen::MatrixXd& P);

// False when neither way gives a finite covariance.
bool StateCovariance(ceres::Problem* problem, const StateCovarianceInput& in,
                     StateCovarianceResult* out);

}  // namespace optikin::estimate

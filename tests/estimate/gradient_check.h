// A cost function's derivatives against ceres::GradientChecker's numeric ones, for the
// estimator's tests.
#pragma once

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <vector>

namespace testing_projected {

// The GradientChecker differentiates numerically by Ridders' method from a first step of
// 1e-2 |x|; whitened residuals (1 / sigma ~ 1e4 per radian) with a Cauchy loss curve on that
// scale, so the first step is taken smaller.
inline void ExpectGradientsOk(const ceres::CostFunction& cost, std::vector<double*> params) {
  ceres::NumericDiffOptions nd;
  nd.ridders_relative_initial_step_size = 1e-5;
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&cost, no_manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(params.data(), 1e-6, &results)) << results.error_log;
}

}  // namespace testing_projected

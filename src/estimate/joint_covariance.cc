#include "joint_covariance.h"

#include <ceres/covariance.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <array>
#include <cmath>
#include <vector>

#include "optikin/estimate/costs.h"

namespace optikin::estimate {

Eigen::MatrixXd SqrtInformation(const Eigen::MatrixXd& P) {
  Eigen::MatrixXd S = 0.5 * (P + P.transpose());
  for (int attempt = 0; attempt < 4; ++attempt) {
    Eigen::LLT<Eigen::MatrixXd> llt(S);
    if (llt.info() == Eigen::Success) {
      const Eigen::MatrixXd U = llt.matrixL();
      return U.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(P.rows(), P.cols()));
    }
    S.diagonal().array() += 1e-12 * std::pow(100.0, attempt) + 1e-14;
  }
  return Eigen::MatrixXd::Identity(P.rows(), P.cols()) * 1e6;
}

bool StateCovariance(ceres::Problem* problem, const StateCovarianceInput& in,
                     StateCovarianceResult* out) {
  // Covariance of x, the marginal over x_prev: the inverse of J^T J of the whitened (and
  // robustified) residuals at the solution. J^T J is formed from each block's Jacobian and
  // inverted by Cholesky when clearly positive definite, else through its eigen-decomposition,
  // which reveals rank: the prior keeps
  // the problem full rank, and should it not be, ceres::Covariance (rank-revealing dense SVD)
  // decides. `covariance_with_ceres` uses ceres::Covariance every frame (same result, ~10x
  // the time; tests check they agree).
  const int n = in.n;
  Eigen::MatrixXd& full = out->full;
  bool ok = false;
  if (!in.with_ceres) {  // (else straight to ceres::Covariance below)
    // J^T J block by block, each cost function evaluated once at the solution (cheaper than
    // Problem::Evaluate, which builds an evaluator for one call).
    // Parameters in H: x, then x_prev (after the first frame), then the polar bias (when
    // the frame has one).
    const bool has_bias = in.polar_bias != nullptr;
    const int m = (in.x_prev ? 2 * n : n) + (has_bias ? 1 : 0);
    auto offset_of = [&](const double* block) {
      return block == in.x ? 0 : block == in.polar_bias ? m - 1 : n;
    };
    auto size_of = [&](const double* block) { return block == in.polar_bias ? 1 : n; };
    // Per group (0: the other blocks, priors and process; 1: marker points; 2: flow) its
    // J^T J, its residuals' sum of squares and their count, for the consistency check below.
    std::array<Eigen::MatrixXd, 3> Hg;
    for (Eigen::MatrixXd& h : Hg) h = Eigen::MatrixXd::Zero(m, m);
    std::array<double, 3> chi2 = {0, 0, 0};
    std::array<int, 3> count = {0, 0, 0};
    std::vector<ceres::ResidualBlockId> ids;
    problem->GetResidualBlocks(&ids);
    bool evaluated = true;
    std::vector<double> res, jac[2];
    for (const ceres::ResidualBlockId id : ids) {
      const ceres::CostFunction* f = problem->GetCostFunctionForResidualBlock(id);
      std::vector<double*> blocks;
      problem->GetParameterBlocksForResidualBlock(id, &blocks);
      const int nr = f->num_residuals();
      res.resize(std::size_t(nr));
      double* J[2] = {nullptr, nullptr};
      int offset[2] = {0, 0}, size[2] = {0, 0};
      for (std::size_t b = 0; b < blocks.size(); ++b) {
        size[b] = size_of(blocks[b]);
        jac[b].resize(std::size_t(nr * size[b]));
        J[b] = jac[b].data();
        offset[b] = offset_of(blocks[b]);
      }
      if (!f->Evaluate(blocks.data(), res.data(), J)) {
        evaluated = false;
        break;
      }
      const int g = dynamic_cast<const LinkBearingsCost*>(f) ? 1
                    : dynamic_cast<const WheelFlowCost*>(f)  ? 2
                                                             : 0;
      Eigen::MatrixXd& H = Hg[std::size_t(g)];
      for (const double r : res) chi2[std::size_t(g)] += r * r;
      count[std::size_t(g)] += nr;
      for (std::size_t b = 0; b < blocks.size(); ++b) {
        const Eigen::Map<
            const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
            Jb(J[b], nr, size[b]);
        for (std::size_t c = b; c < blocks.size(); ++c) {
          const Eigen::Map<
              const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
              Jc(J[c], nr, size[c]);
          const Eigen::MatrixXd JtJ = Jb.transpose() * Jc;
          H.block(offset[b], offset[c], size[b], size[c]) += JtJ;
          if (offset[c] != offset[b])
            H.block(offset[c], offset[b], size[c], size[b]) += JtJ.transpose();
        }
      }
    }
    Eigen::MatrixXd H = Hg[0];
    if (evaluated) {
      // The consistency check: a group whose residuals' chi-square per degree of freedom lies
      // beyond what chance allows (3 sigma of a chi-square's spread) has its information
      // divided by that ratio, so the covariance is what the misfit supports (a noise model
      // too hopeful for these images, a part of the model the images do not follow).
      for (int g = 1; g < 3; ++g) {
        const double dof = std::max(1, count[std::size_t(g)] - n);
        double factor = 1;
        if (in.chi2_inflation && count[std::size_t(g)] > 0 &&
            chi2[std::size_t(g)] > dof + 3 * std::sqrt(2 * dof))
          factor = chi2[std::size_t(g)] / dof;
        (g == 1 ? out->factor_points : out->factor_flow) = factor;
        H += Hg[std::size_t(g)] / factor;
      }
      // Cholesky when it is clearly positive definite (its pivots within 1e7 of each other,
      // i.e. a condition number under ~1e14); otherwise the eigen-decomposition decides.
      Eigen::LLT<Eigen::MatrixXd> llt(H);
      bool done = false;
      if (llt.info() == Eigen::Success) {
        const Eigen::VectorXd d = llt.matrixLLT().diagonal();
        if (d.minCoeff() > 1e-7 * d.maxCoeff()) {
          full = llt.solve(Eigen::MatrixXd::Identity(m, m));
          done = true;
        }
      }
      if (!done) {
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H);
        const Eigen::VectorXd ev = eig.eigenvalues();
        if (eig.info() == Eigen::Success && ev.minCoeff() > 1e-14 * ev.maxCoeff() &&
            ev.minCoeff() > 0) {
          full =
              eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
          done = true;
        }
      }
      if (done) out->x = full.topLeftCorner(n, n);
      ok = done && out->x.allFinite();
    }
  }
  if (!ok) {
    std::vector<std::pair<const double*, const double*>> blocks = {{in.x, in.x}};
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(n, n);
    ceres::Covariance::Options copt;
    copt.algorithm_type = ceres::DENSE_SVD;
    copt.num_threads = 1;
    ceres::Covariance covariance(copt);
    if (covariance.Compute(blocks, problem) &&
        covariance.GetCovarianceBlock(in.x, in.x, C.data()) && C.allFinite()) {
      ok = true;
      out->x = C;
    }
  }
  return ok;
}

}  // namespace optikin::estimate

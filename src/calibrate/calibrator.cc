// One calibration run: the frames fitted with the nominal model, what the log cannot tell held,
// the batch solved, its covariance (with the tag corners' fixed errors considered) and the
// calibrated rover file's parameters (solver.h holds the problem itself).
#include "optikin/calibrate/calibrator.h"

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>

#include "optikin/core/error.h"
#include "solver.h"

namespace optikin::calibrate {

namespace detail {

CalibrationResult Solver::Run() {
  const auto t0 = std::chrono::steady_clock::now();
  if (n_ > estimate::kMaxStates)
    throw UnsupportedError("calibration handles rovers of at most " +
                           std::to_string(estimate::kMaxStates) + " state joints");
  Setup();
  const std::string src = opt_.source.empty() ? std::string("<log>") : opt_.source;
  CalibrationResult res;
  res.frames = int(input_.size());
  res.frames_used = int(frames_.size());
  res.points = points_;
  res.reference_priors = reference_priors_;

  FitFramesAtNominal();
  Evaluate(true, &res.rms_before, &res.rms_angle_before, nullptr);

  HoldUnexcited();
  if (FreeGlobals().empty())
    throw InputError(src, "calibration",
                     "nothing to calibrate: every parameter is held (see --hold, --no-camera, "
                     "--offsets) or not excited by the log");

  // Solve with the priors holding what the data do not see in place; then find what that is
  // and hold it at the rover file's value (HoldUnobserved).
  Solve();
  res.weak_directions = HoldUnobserved(src);
  // What is left, the data see well: the final estimate is theirs alone (the priors only kept
  // the weak directions in place until they were found), and so is its covariance.
  use_priors_ = false;
  Solve();
  res.converged = summary_.termination_type == ceres::CONVERGENCE;
  res.iterations = iterations_;

  const std::vector<int> free = FreeGlobals();
  double ss;
  int nr;
  Eigen::MatrixXd cross;
  const Eigen::MatrixXd S = Information(&ss, &nr, &cross);
  const int G = int(free.size());
  int dof = nr - G;
  for (const Frame& f : frames_) dof -= int(f.free.size());
  res.variance_factor = dof > 0 ? ss / double(dof) : 1.0;
  const Eigen::MatrixXd S_inv = S.ldlt().solve(Eigen::MatrixXd::Identity(G, G));
  // The corners' fixed errors b (sd tag_corner_bias_sigma each) are not estimated; the estimate
  // moves by -S^-1 cross b, so its covariance gains K K^T sigma^2 with K = S^-1 cross (a
  // "consider" covariance).
  const Eigen::MatrixXd K = S_inv * cross;
  const Eigen::MatrixXd C_fixed = std::pow(opt_.tag_corner_bias_sigma, 2) * K * K.transpose();
  const Eigen::MatrixXd C = S_inv * std::max(1.0, res.variance_factor) + C_fixed;
  res.tag_corners = int(corner_basis_.size());

  Evaluate(false, &res.rms_after, &res.rms_angle_after, &res.outliers);

  FillParameters(free, C, C_fixed, &res);
  res.states.resize(input_.size());
  for (std::size_t i = 0; i < input_.size(); ++i) res.states[i] = input_[i].start;
  for (const Frame& f : frames_) res.states[f.index] = f.x;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

void Solver::FillParameters(const std::vector<int>& free, const Eigen::MatrixXd& C,
                            const Eigen::MatrixXd& C_fixed, CalibrationResult* res_out) const {
  CalibrationResult& res = *res_out;
  const int G = int(free.size());
  // The calibrated model and the report's parameters.
  res.rover = model_;
  Rigid3d cam;
  cam.R = kinematics::RotationFromAngleAxis(Vec3d(w_[0], w_[1], w_[2])) * model_.cam_from_mount.R;
  cam.t = model_.cam_from_mount.t + Vec3d(tau_[0], tau_[1], tau_[2]);
  res.rover.cam_from_mount = cam;
  for (std::size_t j = 0; j < res.rover.joints.size(); ++j) {
    const int s = model_.joint_state_index[j];
    if (s >= 0) res.rover.joints[j].zero_offset += dz_[s];
  }
  const int all = int(held_.size());
  res.covariance = Eigen::MatrixXd::Zero(all, all);
  for (int a = 0; a < G; ++a)
    for (int b = 0; b < G; ++b)
      res.covariance(free[std::size_t(a)], free[std::size_t(b)]) = C(a, b);
  for (int g = 0; g < all; ++g) {
    Parameter p;
    p.name = GlobalName(g);
    const bool angle =
        g < 3 || (g >= kCamera && angle_[std::size_t(offset_state_[std::size_t(g - kCamera)])]);
    p.unit = angle ? "rad" : "m";
    p.prior_sigma = PriorSigma(g);
    if (g < 3) {
      p.before = 0;
      p.after = w_[g];
    } else if (g < 6) {
      p.before = model_.cam_from_mount.t[g - 3];
      p.after = cam.t[g - 3];
    } else {
      const int s = offset_state_[std::size_t(g - kCamera)];
      double z0 = 0;
      for (std::size_t j = 0; j < model_.joints.size(); ++j)
        if (model_.joint_state_index[j] == s) z0 = model_.joints[j].zero_offset;
      p.before = z0;
      p.after = z0 + dz_[s];
    }
    p.estimated = held_[std::size_t(g)].empty();
    p.held_because = held_[std::size_t(g)];
    p.sigma = std::sqrt(std::max(0.0, res.covariance(g, g)));
    for (int a = 0; a < G; ++a)
      if (free[std::size_t(a)] == g) p.sigma_fixed = std::sqrt(std::max(0.0, C_fixed(a, a)));
    res.parameters.push_back(p);
  }
}

}  // namespace detail

CalibrationResult Calibrate(const kinematics::RoverModel& nominal,
                            const std::vector<CalibrationFrame>& frames,
                            const CalibrationOptions& options) {
  detail::Solver solver(nominal, frames, options);
  return solver.Run();
}

void CheckOptions(const kinematics::RoverModel& nominal, const CalibrationOptions& options) {
  const std::vector<CalibrationFrame> none;
  detail::Solver solver(nominal, none, options);
  solver.ParseOptions();
}

}  // namespace optikin::calibrate

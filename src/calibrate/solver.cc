#include "solver.h"

#include <ceres/manifold.h>
#include <ceres/ordered_groups.h>
#include <ceres/problem.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "optikin/core/error.h"

namespace optikin::calibrate::detail {

void Solver::ParseOptions() {
  if (!(opt_.tag_corner_bias_sigma >= 0) || !std::isfinite(opt_.tag_corner_bias_sigma))
    throw UsageError("--tag-corner-fixed-sigma: expected a finite value >= 0 [rad], got " +
                     Fmt("%g", opt_.tag_corner_bias_sigma));
  wheel_.assign(std::size_t(n_), false);
  angle_.assign(std::size_t(n_), true);
  for (std::size_t j = 0; j < model_.joints.size(); ++j) {
    const int s = model_.joint_state_index[j];
    if (s < 0) continue;
    wheel_[std::size_t(s)] =
        model_.links[std::size_t(model_.joint_child_link[j])].wheel.has_value();
    angle_[std::size_t(s)] = model_.joints[j].type == kinematics::JointType::kRevolute;
  }
  if (opt_.offsets) {
    for (const std::string& name : *opt_.offsets) {
      const int s = model_.StateIndex(name);
      if (s < 0)
        throw UsageError("--offsets: '" + name + "' is not a state joint of rover '" + model_.name +
                         "' (state joints: " + Join(model_.state_names) + ")");
      if (std::find(offset_state_.begin(), offset_state_.end(), s) == offset_state_.end())
        offset_state_.push_back(s);
    }
  } else {
    for (int s = 0; s < n_; ++s)
      if (!wheel_[std::size_t(s)]) offset_state_.push_back(s);
  }
  held_.assign(std::size_t(kCamera) + offset_state_.size(), "");
  if (!opt_.camera)
    for (int g = 0; g < kCamera; ++g) held_[std::size_t(g)] = "held on request";
  for (const std::string& h : opt_.hold) {
    int found = -1;
    for (int g = 0; g < int(held_.size()); ++g)
      if (GlobalName(g) == h) found = g;
    if (found < 0) {
      std::vector<std::string> names;
      for (int g = 0; g < int(held_.size()); ++g) names.push_back(GlobalName(g));
      throw UsageError("--hold: unknown parameter '" + h + "' (parameters: " + Join(names) + ")");
    }
    held_[std::size_t(found)] = "held on request";
  }
  dz_ = Eigen::VectorXd::Zero(n_);
}

void Solver::Setup() {
  const std::string src = opt_.source.empty() ? std::string("<log>") : opt_.source;
  ParseOptions();

  // The points each frame sees on links that no wheel moves: tag corners and colour markers.
  // (Correction markers and flow measure the wheels, whose zero is not calibrated here.)
  const estimate::KinematicsJacobian kin(model_);
  for (std::size_t i = 0; i < input_.size(); ++i) {
    const CalibrationFrame& in = input_[i];
    std::vector<LinkPoint> points;
    std::vector<const measure::Measurement*> sources;
    std::vector<bool> free(std::size_t(n_), false);
    for (const measure::Measurement& m : in.measurements.measurements) {
      if (m.link < 0 || m.link >= int(model_.links.size())) continue;
      double scale;
      if (m.type == MeasurementType::kTagCorner) {
        scale = opt_.tag_robust_scale;
      } else if (m.type == MeasurementType::kColourMarker) {
        scale = opt_.colour_robust_scale;
      } else {
        continue;
      }
      const std::vector<int>& states = kin.link_states(m.link);
      if (std::any_of(states.begin(), states.end(), [&](int s) { return wheel_[std::size_t(s)]; }))
        continue;
      LinkPoint p;
      if (!estimate::MakeSphereObservation(m.obs, scale, &p)) continue;
      p.p_in_link = m.p_in_link;
      p.link = m.link;
      points.push_back(p);
      sources.push_back(&m);
      for (const int s : states) free[std::size_t(s)] = true;
    }
    if (points.empty()) continue;
    Frame f;
    f.index = i;
    for (int s = 0; s < n_; ++s)
      if (free[std::size_t(s)]) f.free.push_back(s);
    f.x = Eigen::VectorXd::Zero(n_);
    const bool has_ref = in.reference.size() == n_ && in.reference_sigma.size() == n_;
    for (int s = 0; s < n_; ++s) {
      double v = in.start.size() == n_ ? in.start[s] : NAN;
      if (!std::isfinite(v) && has_ref) v = in.reference[s];
      f.x[s] = std::isfinite(v) ? v : 0.0;
    }
    std::vector<int> rows;
    if (has_ref)
      for (const int s : f.free)
        if (std::isfinite(in.reference[s]) && in.reference_sigma[s] > 0) rows.push_back(s);
    if (!rows.empty()) {
      Eigen::MatrixXd L = Eigen::MatrixXd::Zero(int(rows.size()), n_);
      Eigen::VectorXd mean = f.x;
      for (std::size_t r = 0; r < rows.size(); ++r) {
        L(int(r), rows[r]) = 1 / in.reference_sigma[rows[r]];
        mean[rows[r]] = in.reference[rows[r]];
      }
      f.prior = std::make_unique<GaussianPriorCost>(mean, L);
      reference_priors_ += int(rows.size());
    }
    points_ += int(points.size());
    // A tag's corners share fitted edges: whitened together, as in the per-frame problem.
    std::vector<estimate::CorrelatedPoints> groups = estimate::GroupTagCorners(&sources, &points);
    if (opt_.tag_corner_bias_sigma > 0)
      for (std::size_t k = 0; k < sources.size(); ++k) {
        if (sources[k]->type != MeasurementType::kTagCorner) continue;
        const std::string key =
            model_.links[std::size_t(sources[k]->link)].name + "/" + sources[k]->id;
        const auto it = corner_index_.try_emplace(key, int(corner_basis_.size())).first;
        if (it->second == int(corner_basis_.size())) corner_basis_.push_back(points[k].basis);
        f.corners.push_back({int(k), it->second});
        f.corner_maps.push_back(points[k].basis.transpose() *
                                corner_basis_[std::size_t(it->second)]);
      }
    f.cost = std::make_unique<FrameCalibrationCost>(model_, model_.cam_from_mount,
                                                    std::move(points), std::move(groups));
    frames_.push_back(std::move(f));
  }
  if (int(frames_.size()) < opt_.min_frames)
    throw InputError(src, "frames",
                     "calibration needs at least " + std::to_string(opt_.min_frames) +
                         " frames in which markers on the axles or steering are seen; " +
                         std::to_string(frames_.size()) + " of the " +
                         std::to_string(input_.size()) + " frames used have any");
}

// Each frame on its own with the nominal model: the states the nominal model explains the
// frame with (the residual "before"), and where the batch starts.
void Solver::FitFramesAtNominal() {
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    double dz0[estimate::kMaxStates];
    std::fill(dz0, dz0 + estimate::kMaxStates, 0.0);
    double w0[3] = {0, 0, 0}, t0[3] = {0, 0, 0};
    for (std::size_t i = next++; i < frames_.size(); i = next++) {
      Frame& f = frames_[i];
      ceres::Problem::Options po;
      po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
      po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
      ceres::Problem p(po);
      p.AddResidualBlock(f.cost.get(), nullptr, f.x.data(), dz0, w0, t0);
      if (f.prior) p.AddResidualBlock(f.prior.get(), nullptr, f.x.data());
      p.SetParameterBlockConstant(dz0);
      p.SetParameterBlockConstant(w0);
      p.SetParameterBlockConstant(t0);
      std::vector<int> fixed;
      for (int s = 0; s < n_; ++s)
        if (std::find(f.free.begin(), f.free.end(), s) == f.free.end()) fixed.push_back(s);
      std::unique_ptr<ceres::SubsetManifold> m;
      if (!fixed.empty()) {
        m = std::make_unique<ceres::SubsetManifold>(n_, fixed);
        p.SetManifold(f.x.data(), m.get());
      }
      ceres::Solver::Options so;
      so.linear_solver_type = ceres::DENSE_QR;
      so.max_num_iterations = 50;
      so.logging_type = ceres::SILENT;
      so.num_threads = 1;
      ceres::Solver::Summary sum;
      ceres::Solve(so, &p, &sum);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, opt_.threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

void Solver::Solve() {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds;
  std::vector<std::unique_ptr<ceres::CostFunction>> priors;
  auto subset = [&](double* block, int size, const std::vector<int>& fixed) {
    if (int(fixed.size()) == size) {
      problem.SetParameterBlockConstant(block);
    } else if (!fixed.empty()) {
      manifolds.push_back(std::make_unique<ceres::SubsetManifold>(size, fixed));
      problem.SetManifold(block, manifolds.back().get());
    }
  };
  for (Frame& f : frames_) {
    problem.AddResidualBlock(f.cost.get(), nullptr, f.x.data(), dz_.data(), w_, tau_);
    if (f.prior) problem.AddResidualBlock(f.prior.get(), nullptr, f.x.data());
  }
  // Priors on the globals around the rover file's values; held ones are fixed there.
  std::vector<int> fixed_w, fixed_t, fixed_z;
  for (int g = 0; g < int(held_.size()); ++g) {
    const bool held = !held_[std::size_t(g)].empty();
    if (held) GlobalValue(g) = 0;
    if (g < 3) {
      if (held) fixed_w.push_back(g);
    } else if (g < 6) {
      if (held) fixed_t.push_back(g - 3);
    }
  }
  for (int s = 0; s < n_; ++s) {
    const auto it = std::find(offset_state_.begin(), offset_state_.end(), s);
    if (it == offset_state_.end() ||
        !held_[std::size_t(kCamera + (it - offset_state_.begin()))].empty()) {
      dz_[s] = 0;
      fixed_z.push_back(s);
    }
  }
  auto add_prior = [&](double* block, int size, int g0) {
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(size, size);
    for (int i = 0; i < size; ++i) L(i, i) = 1 / PriorSigma(g0 + i);
    priors.push_back(std::make_unique<GaussianPriorCost>(Eigen::VectorXd::Zero(size), L));
    problem.AddResidualBlock(priors.back().get(), nullptr, block);
  };
  if (use_priors_) add_prior(w_, 3, 0);
  if (use_priors_) add_prior(tau_, 3, 3);
  if (use_priors_) {
    std::vector<int> rows;
    for (int s = 0; s < n_; ++s)
      if (std::find(fixed_z.begin(), fixed_z.end(), s) == fixed_z.end()) rows.push_back(s);
    if (!rows.empty()) {
      Eigen::MatrixXd L = Eigen::MatrixXd::Zero(int(rows.size()), n_);
      for (std::size_t r = 0; r < rows.size(); ++r) {
        const int g = kCamera + int(std::find(offset_state_.begin(), offset_state_.end(), rows[r]) -
                                    offset_state_.begin());
        L(int(r), rows[r]) = 1 / PriorSigma(g);
      }
      priors.push_back(std::make_unique<GaussianPriorCost>(Eigen::VectorXd::Zero(n_), L));
      problem.AddResidualBlock(priors.back().get(), nullptr, dz_.data());
    }
  }
  subset(w_, 3, fixed_w);
  subset(tau_, 3, fixed_t);
  subset(dz_.data(), n_, fixed_z);
  for (Frame& f : frames_) {
    std::vector<int> fixed;
    for (int s = 0; s < n_; ++s)
      if (std::find(f.free.begin(), f.free.end(), s) == f.free.end()) fixed.push_back(s);
    subset(f.x.data(), n_, fixed);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (Frame& f : frames_) ordering->AddElementToGroup(f.x.data(), 0);
  ordering->AddElementToGroup(dz_.data(), 1);
  ordering->AddElementToGroup(w_, 1);
  ordering->AddElementToGroup(tau_, 1);
  so.linear_solver_ordering = ordering;
  so.max_num_iterations = opt_.max_iterations;
  so.function_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-12;
  so.num_threads = std::max(1, opt_.threads);
  so.logging_type = ceres::SILENT;
  ceres::Solve(so, &problem, &summary_);
  iterations_ += int(summary_.iterations.size()) - 1;
  // A revolute joint's kinematics repeat every turn: an offset that ended a whole turn away (a
  // large first step from a poor start) is the same calibration as the small one.
  for (int s = 0; s < n_; ++s)
    if (angle_[std::size_t(s)]) dz_[s] = std::remainder(dz_[s], 2 * kPi);
}

Eigen::MatrixXd Solver::Information(double* sum_sq, int* num_residuals, Eigen::MatrixXd* cross) {
  const std::vector<int> free = FreeGlobals();
  const int G = int(free.size()), Q = 2 * int(corner_basis_.size());
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(G, G);
  if (cross) cross->setZero(G, Q);
  *sum_sq = 0;
  *num_residuals = 0;
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  for (Frame& f : frames_) {
    const int m = f.cost->num_residuals();
    Eigen::VectorXd r(m);
    RowMat Jx(m, n_), Jz(m, n_), Jw(m, 3), Jt(m, 3);
    const double* params[] = {f.x.data(), dz_.data(), w_, tau_};
    double* jac[] = {Jx.data(), Jz.data(), Jw.data(), Jt.data()};
    if (!f.cost->Evaluate(params, r.data(), jac)) continue;
    *sum_sq += r.squaredNorm();
    *num_residuals += m;
    const int k = int(f.free.size());
    Eigen::MatrixXd A(m, k), B(m, G);
    for (int c = 0; c < k; ++c) A.col(c) = Jx.col(f.free[std::size_t(c)]);
    for (int c = 0; c < G; ++c) {
      const int g = free[std::size_t(c)];
      if (g < 3)
        B.col(c) = Jw.col(g);
      else if (g < 6)
        B.col(c) = Jt.col(g - 3);
      else
        B.col(c) = Jz.col(offset_state_[std::size_t(g - kCamera)]);
    }
    Eigen::MatrixXd Hff = A.transpose() * A;
    if (f.prior) {
      const int rp = f.prior->num_residuals();
      Eigen::VectorXd rr(rp);
      RowMat Jp(rp, n_);
      const double* pp[] = {f.x.data()};
      double* jp[] = {Jp.data()};
      f.prior->Evaluate(pp, rr.data(), jp);
      *sum_sq += rr.squaredNorm();
      *num_residuals += rp;
      Eigen::MatrixXd Ap(rp, k);
      for (int c = 0; c < k; ++c) Ap.col(c) = Jp.col(f.free[std::size_t(c)]);
      Hff += Ap.transpose() * Ap;
    }
    const Eigen::MatrixXd Hfg = A.transpose() * B;
    // Pseudo-inverse: a state the frame cannot see (too few points, no reading) says nothing.
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hff);
    const Eigen::VectorXd ev = es.eigenvalues();
    const double tol = std::max(1e-300, ev.cwiseAbs().maxCoeff() * 1e-12);
    Eigen::VectorXd inv(k);
    for (int i = 0; i < k; ++i) inv[i] = ev[i] > tol ? 1 / ev[i] : 0;
    const Eigen::MatrixXd V = es.eigenvectors();
    const Eigen::MatrixXd VtH = V.transpose() * Hfg;
    S += B.transpose() * B - VtH.transpose() * inv.asDiagonal() * VtH;
    if (!cross || f.corners.empty()) continue;
    // The residuals' derivative with respect to the corners' fixed errors, then the same
    // elimination of the frame's states.
    RowMat D = RowMat::Zero(m, Q);
    for (std::size_t c = 0; c < f.corners.size(); ++c)
      D.block<2, 2>(2 * f.corners[c].first, 2 * f.corners[c].second) = f.corner_maps[c];
    if (!f.cost->WhitenTangentRows(params, D.data(), Q)) continue;
    const Eigen::MatrixXd VtD = V.transpose() * (A.transpose() * D);
    *cross += B.transpose() * D - VtH.transpose() * inv.asDiagonal() * VtD;
  }
  return 0.5 * (S + S.transpose());
}

// Residuals of the bearings at the current values (`nominal`: at the states fitted with the
// nominal model, which FitFramesAtNominal left in `x`).
void Solver::Evaluate(bool nominal, double* rms, double* rms_angle, int* outliers) {
  double zero_n[estimate::kMaxStates] = {};
  double zero3[3] = {0, 0, 0};
  double sum = 0, sum_angle = 0;
  long count = 0;
  int out = 0;
  for (Frame& f : frames_) {
    const auto& pts = f.cost->points();
    std::vector<double> r(std::size_t(f.cost->num_residuals()));
    // Whitened, without the robust loss: the cost with every point's scale set to 0.
    std::vector<LinkPoint> plain = pts;
    for (LinkPoint& p : plain) p.robust_scale = 0;
    const FrameCalibrationCost c(model_, model_.cam_from_mount, plain, f.cost->groups());
    const double* params[] = {f.x.data(), nominal ? zero_n : dz_.data(), nominal ? zero3 : w_,
                              nominal ? zero3 : tau_};
    if (!c.Evaluate(params, r.data(), nullptr)) continue;
    // Back to radians: e = W^-1 r for each group of correlated corners, L^-1 r for a point.
    std::vector<double> e_rad = r;
    for (const estimate::CorrelatedPoints& g : c.groups()) {
      Eigen::Map<Eigen::VectorXd> eg(e_rad.data() + 2 * g.first, 2 * g.count);
      g.sqrt_info.triangularView<Eigen::Lower>().solveInPlace(eg);
    }
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const double e2 = r[2 * i] * r[2 * i] + r[2 * i + 1] * r[2 * i + 1];
      sum += e2;
      const Vec2d e = plain[i].sqrt_info.inverse() * Vec2d(e_rad[2 * i], e_rad[2 * i + 1]);
      sum_angle += e.squaredNorm();
      count += 2;
      if (pts[i].robust_scale > 0 && std::sqrt(e2) > 3 * pts[i].robust_scale) ++out;
    }
  }
  *rms = count ? std::sqrt(sum / double(count)) : 0;
  *rms_angle = count ? std::sqrt(sum_angle / double(count)) : 0;
  if (outliers) *outliers = out;
}

}  // namespace optikin::calibrate::detail

#include "optikin/calibrate/calibrator.h"

#include <ceres/manifold.h>
#include <ceres/ordered_groups.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include "optikin/core/error.h"
#include "optikin/estimate/costs.h"

namespace optikin::calibrate {

namespace {

using estimate::FrameCalibrationCost;
using estimate::GaussianPriorCost;
using estimate::LinkPoint;
using kinematics::Rigid3d;
using measure::MeasurementType;

// The global parameters: w (3), tau (3), then the candidate zero offsets.
constexpr int kCamera = 6;

struct Frame {
  std::size_t index = 0;  // in the input
  std::unique_ptr<FrameCalibrationCost> cost;
  std::unique_ptr<GaussianPriorCost> prior;  // reference readings (null: none)
  std::vector<int> free;                     // the states the frame's points depend on
  Eigen::VectorXd x;                         // its state
  // Tag corners with a fixed error: (point, corner) pairs, and for each the map from the
  // corner's fixed tangent-plane basis to this frame's (B^T B_corner).
  std::vector<std::pair<int, int>> corners;
  std::vector<Mat2d> corner_maps;
};

std::string Join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string Fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

// A parameter's value in readable units: degrees or millimetres.
double Readable(const Parameter& p, double v) { return p.unit == "rad" ? RadToDeg(v) : v * 1e3; }
const char* ReadableUnit(const Parameter& p) { return p.unit == "rad" ? "deg" : "mm"; }

class Solver {
 public:
  Solver(const kinematics::RoverModel& nominal, const std::vector<CalibrationFrame>& frames,
         const CalibrationOptions& o)
      : model_(nominal), input_(frames), opt_(o), n_(nominal.num_states()) {}

  CalibrationResult Run();
  void ParseOptions();  // throws UsageError for unknown names

 private:
  void Setup();
  void FitFramesAtNominal();
  void Solve();
  // The data's information on the free globals, the frames' states eliminated (Schur
  // complement), in the globals' own units; the squared residuals (bearings and readings) and
  // their count come back in sum_sq and num_residuals. With `cross`: the information between
  // the free globals and the tag corners' fixed errors (G x 2 per corner), the same way.
  Eigen::MatrixXd Information(double* sum_sq, int* num_residuals, Eigen::MatrixXd* cross = nullptr);
  void Evaluate(bool nominal, double* rms, double* rms_angle, int* outliers);
  std::vector<int> FreeGlobals() const {
    std::vector<int> f;
    for (int g = 0; g < int(held_.size()); ++g)
      if (held_[std::size_t(g)].empty()) f.push_back(g);
    return f;
  }
  double PriorSigma(int g) const {
    if (g < 3) return opt_.prior_rotation_sigma;
    if (g < 6) return opt_.prior_translation_sigma;
    return angle_[std::size_t(offset_state_[std::size_t(g - kCamera)])]
               ? opt_.prior_angle_offset_sigma
               : opt_.prior_length_offset_sigma;
  }
  std::string GlobalName(int g) const {
    static const char* cam[] = {"camera.rotation_x",    "camera.rotation_y",
                                "camera.rotation_z",    "camera.translation_x",
                                "camera.translation_y", "camera.translation_z"};
    if (g < kCamera) return cam[g];
    return model_.state_names[std::size_t(offset_state_[std::size_t(g - kCamera)])];
  }
  // Global g's value in the blocks (w, tau, dz).
  double& GlobalValue(int g) {
    if (g < 3) return w_[g];
    if (g < 6) return tau_[g - 3];
    return dz_[offset_state_[std::size_t(g - kCamera)]];
  }

  const kinematics::RoverModel& model_;
  const std::vector<CalibrationFrame>& input_;
  CalibrationOptions opt_;
  int n_;
  std::vector<bool> wheel_, angle_;
  std::vector<int> offset_state_;  // candidate offsets, as state indices
  std::vector<std::string> held_;  // per global: why it is held ("" = estimated)
  std::vector<Frame> frames_;
  Eigen::VectorXd dz_;
  double w_[3] = {0, 0, 0}, tau_[3] = {0, 0, 0};
  int points_ = 0, reference_priors_ = 0;
  // The tag corners seen (link and id), each with its tangent basis where first seen.
  std::map<std::string, int> corner_index_;
  std::vector<Mat32d> corner_basis_;
  ceres::Solver::Summary summary_;
  int iterations_ = 0;
  bool use_priors_ = true;
};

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
    throw InputError(src, "cam0/data.csv",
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

  // Offsets the log does not move their joint enough for, and the starting offsets: the
  // median difference between the nominal model's states and the readings.
  for (std::size_t c = 0; c < offset_state_.size(); ++c) {
    const int s = offset_state_[c], g = kCamera + int(c);
    std::vector<double> seen, diff;
    for (const Frame& f : frames_) {
      if (std::find(f.free.begin(), f.free.end(), s) == f.free.end()) continue;
      const CalibrationFrame& in = input_[f.index];
      const bool ref = in.reference.size() == n_ && std::isfinite(in.reference[s]) &&
                       in.reference_sigma.size() == n_ && in.reference_sigma[s] > 0;
      seen.push_back(ref ? in.reference[s] : f.x[s]);
      if (ref) diff.push_back(f.x[s] - in.reference[s]);
    }
    const double range = seen.empty() ? 0
                                      : *std::max_element(seen.begin(), seen.end()) -
                                            *std::min_element(seen.begin(), seen.end());
    const double need = angle_[std::size_t(s)] ? opt_.min_angle_range : opt_.min_length_range;
    if (held_[std::size_t(g)].empty() && range < need) {
      const bool a = angle_[std::size_t(s)];
      held_[std::size_t(g)] =
          "not excited: the joint moved over " +
          Fmt(a ? "%.2f deg" : "%.1f mm", a ? RadToDeg(range) : range * 1e3) + " in the log, " +
          Fmt(a ? "%.1f deg" : "%.1f mm", a ? RadToDeg(need) : need * 1e3) + " needed";
    }
    if (held_[std::size_t(g)].empty() && !diff.empty()) {
      std::nth_element(diff.begin(), diff.begin() + long(diff.size() / 2), diff.end());
      dz_[s] = diff[diff.size() / 2];
      for (Frame& f : frames_) f.x[s] -= dz_[s];
    }
  }
  if (FreeGlobals().empty())
    throw InputError(src, "calibration",
                     "nothing to calibrate: every parameter is held (see --hold, --no-camera, "
                     "--offsets) or not excited by the log");

  // Solve with the priors holding what the data do not see in place; then find what that is.
  // The parameters are taken in order, the camera's first (its pose is what a calibration is
  // for), and each is kept only if the data see it apart from those kept before it: its
  // information with theirs eliminated is at least min_information times its prior's (a
  // pivoted Cholesky of the information in prior units). What fails is held at the rover
  // file's value, naming what it moves together with.
  Solve();
  std::vector<WeakDirection> weak;
  {
    const std::vector<int> free = FreeGlobals();
    double ss;
    int nr;
    const Eigen::MatrixXd S = Information(&ss, &nr);
    const int G = int(free.size());
    Eigen::VectorXd d(G);
    for (int i = 0; i < G; ++i) d[i] = PriorSigma(free[std::size_t(i)]);
    const Eigen::MatrixXd Sn = d.asDiagonal() * S * d.asDiagonal();
    std::vector<int> kept;  // indices into `free`
    for (int i = 0; i < G; ++i) {
      const int k = int(kept.size());
      Eigen::MatrixXd A(k, k);
      Eigen::VectorXd b(k);
      for (int r = 0; r < k; ++r) {
        b[r] = Sn(kept[std::size_t(r)], i);
        for (int c = 0; c < k; ++c) A(r, c) = Sn(kept[std::size_t(r)], kept[std::size_t(c)]);
      }
      const Eigen::VectorXd c = k ? Eigen::VectorXd(A.ldlt().solve(b)) : Eigen::VectorXd();
      const double info = Sn(i, i) - (k ? b.dot(c) : 0.0);
      if (info >= opt_.min_information) {
        kept.push_back(i);
        continue;
      }
      // Moving this parameter by one prior sigma is undone by the kept ones moving by -c.
      WeakDirection wd;
      wd.information = std::max(0.0, info);
      const int g = free[std::size_t(i)];
      wd.held = GlobalName(g);
      const double norm = std::sqrt(1 + (k ? c.squaredNorm() : 0.0));
      wd.components.push_back({wd.held, 1 / norm});
      std::vector<std::string> others;
      for (int r = 0; r < k; ++r)
        if (std::abs(c[r]) / norm > 0.05) {
          const std::string name = GlobalName(free[std::size_t(kept[std::size_t(r)])]);
          wd.components.push_back({name, -c[r] / norm});
          others.push_back(name);
        }
      held_[std::size_t(g)] =
          others.empty() ? "not seen by the data (the frames' joint states absorb it)"
                         : "seen only together with " + Join(others) + " (data/prior information " +
                               Fmt("%.3g", wd.information) + ")";
      weak.push_back(wd);
    }
    if (FreeGlobals().empty())
      throw InputError(src, "calibration",
                       "nothing to calibrate: the log constrains none of the parameters");
  }
  res.weak_directions = weak;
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
  res.states.resize(input_.size());
  for (std::size_t i = 0; i < input_.size(); ++i) res.states[i] = input_[i].start;
  for (const Frame& f : frames_) res.states[f.index] = f.x;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace

CalibrationResult Calibrate(const kinematics::RoverModel& nominal,
                            const std::vector<CalibrationFrame>& frames,
                            const CalibrationOptions& options) {
  Solver solver(nominal, frames, options);
  return solver.Run();
}

void CheckOptions(const kinematics::RoverModel& nominal, const CalibrationOptions& options) {
  const std::vector<CalibrationFrame> none;
  Solver solver(nominal, none, options);
  solver.ParseOptions();
}

void ReferenceAtFrames(const io::JointTable& table, const std::vector<std::string>& joints,
                       const std::vector<double>& sensor_sigma, const std::vector<TimestampNs>& t,
                       TimestampNs half_window_ns, std::vector<Eigen::VectorXd>* value,
                       std::vector<Eigen::VectorXd>* sigma) {
  const int n = int(joints.size());
  value->assign(t.size(), Eigen::VectorXd::Constant(n, NAN));
  sigma->assign(t.size(), Eigen::VectorXd::Constant(n, NAN));
  for (int j = 0; j < n; ++j) {
    const double sd = j < int(sensor_sigma.size()) ? sensor_sigma[std::size_t(j)] : 0;
    if (!(sd > 0)) continue;
    const auto col = std::find(table.joints.begin(), table.joints.end(), joints[std::size_t(j)]);
    if (col == table.joints.end()) continue;
    const std::size_t c = std::size_t(col - table.joints.begin());
    std::vector<TimestampNs> ts;
    std::vector<double> ys;
    for (std::size_t r = 0; r < table.rows.size(); ++r) {
      const double y = c < table.rows[r].size() ? table.rows[r][c] : NAN;
      if (std::isfinite(y)) {
        ts.push_back(table.timestamps_ns[r]);
        ys.push_back(y);
      }
    }
    std::size_t lo = 0;
    for (std::size_t f = 0; f < t.size(); ++f) {
      while (lo < ts.size() && ts[lo] < t[f] - half_window_ns) ++lo;
      // y = a + b d, d = time from the frame [s]: least squares, a and its variance.
      double s0 = 0, s1 = 0, s2 = 0, sy = 0, sdy = 0;
      for (std::size_t i = lo; i < ts.size() && ts[i] <= t[f] + half_window_ns; ++i) {
        const double d = double(ts[i] - t[f]) * 1e-9;
        s0 += 1;
        s1 += d;
        s2 += d * d;
        sy += ys[i];
        sdy += d * ys[i];
      }
      const double det = s0 * s2 - s1 * s1;
      if (s0 < 2 || !(det > 1e-12 * std::max(1.0, s0 * s2))) continue;
      (*value)[f][j] = (s2 * sy - s1 * sdy) / det;
      (*sigma)[f][j] = sd * std::sqrt(s2 / det);
    }
  }
}

std::string FormatReport(const CalibrationResult& r) {
  std::ostringstream o;
  char line[256];
  o << "Calibration: " << r.frames_used << " of " << r.frames << " frames used, " << r.points
    << " bearings, " << r.reference_priors << " reference readings\n";
  std::snprintf(line, sizeof line,
                "Residual RMS (whitened): %.3f before -> %.3f after  (%.3f -> %.3f mrad)\n",
                r.rms_before, r.rms_after, r.rms_angle_before * 1e3, r.rms_angle_after * 1e3);
  o << line;
  std::snprintf(line, sizeof line,
                "Solver: %d iterations, %s, %.1f s; variance factor %.2f; %d outliers\n\n",
                r.iterations, r.converged ? "converged" : "NOT converged", r.seconds,
                r.variance_factor, r.outliers);
  o << line;
  if (r.tag_corners > 0)
    o << "Sigma includes " << r.tag_corners
      << " tag corners' fixed errors (the same in every frame; \"of it fixed\")\n\n";
  std::snprintf(line, sizeof line, "%-26s %12s %12s %10s %10s %10s  %s\n", "parameter", "before",
                "after", "sigma", "of it fixed", "change", "");
  o << line;
  for (const Parameter& p : r.parameters) {
    const std::string unit = std::string("[") + ReadableUnit(p) + "]";
    if (p.estimated) {
      std::snprintf(line, sizeof line, "%-26s %12.4f %12.4f %10.4f %10.4f %10.4f  %s\n",
                    (p.name + " " + unit).c_str(), Readable(p, p.before), Readable(p, p.after),
                    Readable(p, p.sigma), Readable(p, p.sigma_fixed),
                    Readable(p, p.after - p.before), "");
    } else {
      std::snprintf(line, sizeof line, "%-26s %12.4f %12s %10s %10s %10s  held: %s\n",
                    (p.name + " " + unit).c_str(), Readable(p, p.before), "(held)", "-", "-", "-",
                    p.held_because.c_str());
    }
    o << line;
  }
  if (!r.weak_directions.empty()) {
    o << "\nNot observable in this log (held at the rover file's values):\n";
    for (const WeakDirection& w : r.weak_directions) {
      o << "  " << w.held << ": the data sees only the combination";
      for (const auto& [name, c] : w.components) o << " " << Fmt("%+.2f", c) << " " << name;
      o << "\n";
    }
  }
  return o.str();
}

}  // namespace optikin::calibrate

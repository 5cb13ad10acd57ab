#include "optikin/estimate/costs.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <map>
#include <string>

namespace optikin::estimate {

using kinematics::Rigid3d;

bool MakeSphereObservation(const camera::BearingMeasurement& obs, double robust_scale,
                           SphereObservation* out) {
  const Mat2d& c = obs.cov_tangent;
  if (!c.allFinite() || !obs.bearing.allFinite()) return false;
  const Mat2d sym = 0.5 * (c + c.transpose());
  Eigen::LLT<Mat2d> llt(sym);
  if (llt.info() != Eigen::Success || !(sym.determinant() > 0)) return false;
  // cov = U U^T (U = lower factor) -> cov^-1 = U^-T U^-1, so L = U^-1.
  const Mat2d U = llt.matrixL();
  out->sqrt_info = U.inverse();
  out->basis = obs.tangent_basis;
  out->robust_scale = robust_scale;
  return out->sqrt_info.allFinite();
}

namespace {

// The Cauchy loss as a factor on the residual: g(s) = sqrt(rho(s) / s) and dg/ds, at
// s = |r|^2 of one measurement's two whitened rows.
void CauchyFactors(double c, const double* r, double* g, double* dg) {
  const double c2 = c * c;
  const double s = r[0] * r[0] + r[1] * r[1];
  if (s < 1e-10 * c2) {
    *g = 1 - s / (4 * c2);
    *dg = -1 / (4 * c2);
  } else {
    const double rho = c2 * std::log1p(s / c2);
    const double drho = 1 / (1 + s / c2);
    *g = std::sqrt(rho / s);
    *dg = (drho * s - rho) / (2 * s * s * *g);
  }
}

// J' = (g I + 2 g' r r^T) J on two rows of `cols` columns (row-major), r before the loss.
void RobustRows(double g, double dg, const double* r, double* J, int cols) {
  for (int k = 0; k < cols; ++k) {
    const double j0 = J[k], j1 = J[cols + k];
    const double rj = r[0] * j0 + r[1] * j1;
    J[k] = g * j0 + 2 * dg * r[0] * rj;
    J[cols + k] = g * j1 + 2 * dg * r[1] * rj;
  }
}

// A group's rows of a row-major Jacobian block of `cols` columns multiplied by its sqrt_info.
void WhitenRows(const CorrelatedPoints& g, double* J, int cols) {
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Jg(
      J + std::size_t(2 * g.first) * std::size_t(cols), 2 * g.count, cols);
  Jg = g.sqrt_info.triangularView<Eigen::Lower>() * Jg;
}

// A group's rows of the residual (and of one Jacobian block, unless null) whitened.
void WhitenGroup(const CorrelatedPoints& g, double* residuals, double* J, int cols) {
  Eigen::Map<Eigen::VectorXd> r(residuals + 2 * g.first, 2 * g.count);
  r = g.sqrt_info.triangularView<Eigen::Lower>() * r;
  if (J) WhitenRows(g, J, cols);
}

// After the point-wise whitening: the groups' joint whitening, then each point's robust loss,
// on the residual and on the rows of every Jacobian block that is asked for (`blocks` of them,
// row-major, `cols[b]` columns; null blocks skipped).
template <typename Point>
void WhitenAndRobustify(const std::vector<Point>& points,
                        const std::vector<CorrelatedPoints>& groups, double* residuals,
                        double* const* J, const int* cols, int blocks) {
  for (const CorrelatedPoints& g : groups) {
    WhitenGroup(g, residuals, nullptr, 0);
    for (int b = 0; b < blocks; ++b)
      if (J[b]) WhitenRows(g, J[b], cols[b]);
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double c = points[i].robust_scale;
    if (!(c > 0)) continue;
    double* r = residuals + 2 * i;
    double g, dg;
    CauchyFactors(c, r, &g, &dg);
    for (int b = 0; b < blocks; ++b)
      if (J[b]) RobustRows(g, dg, r, J[b] + 2 * i * std::size_t(cols[b]), cols[b]);
    r[0] *= g;
    r[1] *= g;
  }
}

}  // namespace

void RobustifyInPlace(double c, double* r, double* J, int cols) {
  if (!(c > 0)) return;
  double g, dg;
  CauchyFactors(c, r, &g, &dg);
  if (J) RobustRows(g, dg, r, J, cols);
  r[0] *= g;
  r[1] *= g;
}

bool MakeCorrelatedPoints(int first, const Eigen::MatrixXd& cov, CorrelatedPoints* out) {
  if (cov.rows() != cov.cols() || cov.rows() % 2 != 0 || cov.rows() == 0 || !cov.allFinite())
    return false;
  const Eigen::MatrixXd sym = 0.5 * (cov + cov.transpose());
  Eigen::LLT<Eigen::MatrixXd> llt(sym);
  if (llt.info() != Eigen::Success) return false;
  // cov = U U^T -> cov^-1 = U^-T U^-1: sqrt_info = U^-1, lower triangular.
  const int n = int(sym.rows());
  Eigen::MatrixXd W = Eigen::MatrixXd::Identity(n, n);
  llt.matrixL().solveInPlace(W);
  if (!W.allFinite()) return false;
  out->first = first;
  out->count = n / 2;
  out->sqrt_info = W.triangularView<Eigen::Lower>();
  return true;
}

template <typename Point>
std::vector<CorrelatedPoints> GroupTagCorners(std::vector<const measure::Measurement*>* ms,
                                              std::vector<Point>* points) {
  std::vector<CorrelatedPoints> groups;
  const std::size_t n = ms->size();
  if (points->size() != n) return groups;
  // The corners of each (link, tag), by corner index.
  std::map<std::pair<int, std::string>, std::vector<std::pair<int, std::size_t>>> tags;
  for (std::size_t i = 0; i < n; ++i) {
    const measure::Measurement& m = *(*ms)[i];
    if (m.type != measure::MeasurementType::kTagCorner) continue;
    const std::size_t colon = m.id.find(':');
    if (colon == std::string::npos || colon + 2 != m.id.size()) continue;
    const int k = m.id[colon + 1] - '0';
    if (k < 0 || k > 3) continue;
    tags[{m.link, m.id.substr(0, colon)}].push_back({k, i});
  }
  std::vector<bool> grouped(n, false);
  std::vector<std::size_t> order;
  std::vector<std::size_t> tail;
  for (auto& [key, corners] : tags) {
    std::sort(corners.begin(), corners.end());
    const int c = int(corners.size());
    if (c < 2) continue;
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(2 * c, 2 * c);
    bool correlated = false, distinct = true;
    for (int a = 0; a < c; ++a) {
      const measure::Measurement& ma = *(*ms)[corners[std::size_t(a)].second];
      cov.block<2, 2>(2 * a, 2 * a) = ma.obs.cov_tangent;
      if (a > 0 && corners[std::size_t(a)].first == corners[std::size_t(a - 1)].first)
        distinct = false;
      for (int b = 0; b < c; ++b) {
        const int ka = corners[std::size_t(a)].first, kb = corners[std::size_t(b)].first;
        // The next corner's cross-covariance from this one; the opposite one's from the lower
        // of the two (either would do: one is the other's transpose).
        const Mat2d* x = kb == (ka + 1) % 4 ? &ma.cov_tangent_next
                         : kb == ka + 2     ? &ma.cov_tangent_opposite
                                            : nullptr;
        if (!x || a == b) continue;
        if (!x->isZero(0)) correlated = true;
        cov.block<2, 2>(2 * a, 2 * b) = *x;
        cov.block<2, 2>(2 * b, 2 * a) = x->transpose();
      }
    }
    CorrelatedPoints g;
    if (!correlated || !distinct || !MakeCorrelatedPoints(0, cov, &g)) continue;
    g.first = int(tail.size());  // offset among the grouped points, fixed below
    for (const auto& [k, i] : corners) {
      grouped[i] = true;
      tail.push_back(i);
    }
    groups.push_back(std::move(g));
  }
  if (groups.empty()) return groups;
  for (std::size_t i = 0; i < n; ++i)
    if (!grouped[i]) order.push_back(i);
  const int offset = int(order.size());
  order.insert(order.end(), tail.begin(), tail.end());
  for (CorrelatedPoints& g : groups) g.first += offset;
  std::vector<const measure::Measurement*> ms2;
  std::vector<Point> p2;
  ms2.reserve(n);
  p2.reserve(n);
  for (const std::size_t i : order) {
    ms2.push_back((*ms)[i]);
    p2.push_back((*points)[i]);
    if (grouped[i]) p2.back().sqrt_info = Mat2d::Identity();
  }
  *ms = std::move(ms2);
  *points = std::move(p2);
  return groups;
}

template std::vector<CorrelatedPoints> GroupTagCorners(std::vector<const measure::Measurement*>*,
                                                       std::vector<PointObservation>*);
template std::vector<CorrelatedPoints> GroupTagCorners(std::vector<const measure::Measurement*>*,
                                                       std::vector<LinkPoint>*);

namespace {

// One point's two Jacobian rows, given over the compact columns `cols` (row-major, `stride`
// columns, from column `first`), written into its full 2 x n rows with zeros elsewhere.
void ScatterRows(const double* J, int stride, int first, const std::vector<int>& cols, int n,
                 double* out) {
  std::fill(out, out + 2 * n, 0.0);
  for (std::size_t c = 0; c < cols.size(); ++c) {
    out[cols[c]] = J[first + int(c)];
    out[n + cols[c]] = J[stride + first + int(c)];
  }
}

}  // namespace

LinkBearingsCost::LinkBearingsCost(std::shared_ptr<KinematicsCache> kin,
                                   const Rigid3d& cam_from_mount, int link,
                                   std::vector<PointObservation> points,
                                   std::vector<CorrelatedPoints> groups, bool polar_bias)
    : kin_(std::move(kin)),
      cam_from_mount_(cam_from_mount),
      link_(link),
      points_(std::move(points)),
      groups_(std::move(groups)),
      polar_bias_(polar_bias) {
  set_num_residuals(int(2 * points_.size()));
  mutable_parameter_block_sizes()->push_back(kin_->model().num_states());
  if (polar_bias_) mutable_parameter_block_sizes()->push_back(1);
}

Vec2d PolarBiasDirection(const Mat32d& basis, const Vec3d& bearing) {
  const Vec3d b = bearing.normalized();
  // d b / d theta for theta the angle from +z: along b (b . z) - z, of length sin(theta).
  const Vec3d t = b * b.z() - Vec3d::UnitZ();
  const double len = t.norm();
  if (!(len > 1e-9)) return Vec2d::Zero();
  return basis.transpose() * (t / len);
}

bool LinkBearingsCost::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  const KinematicsJacobian& kin = kin_->At(parameters[0]);
  const int n = kin.num_states();
  const Rigid3d& mount_from_link = kin.mount_from_link(link_);
  const Rigid3d cam_from_link = cam_from_mount_ * mount_from_link;
  double* J = jacobians ? jacobians[0] : nullptr;
  // Only the states on the link's chain have non-zero columns.
  const std::vector<int>& cols = kin.link_states(link_);
  const int k = int(cols.size());
  Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor, 3, kMaxStates> Jc(3, k);
  Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor, 2, kMaxStates> Jr(2, k);
  // Each point's rows (whitened by its own sqrt_info), then the groups' joint whitening, then
  // the robust losses.
  const double beta = polar_bias_ ? parameters[1][0] : 0.0;
  double* Jb = polar_bias_ && jacobians ? jacobians[1] : nullptr;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const PointObservation& o = points_[i];
    const Vec3d p_in_cam = cam_from_link * o.p_in_link;
    if (!(p_in_cam.squaredNorm() > 0)) return false;
    double* r = residuals + 2 * i;
    Mat23d dr_dp;
    SphereResidual(o, p_in_cam, r, J ? &dr_dp : nullptr);
    if (polar_bias_) {
      const Vec2d lt = o.sqrt_info * o.polar_bias_tangent;
      r[0] += beta * lt[0];
      r[1] += beta * lt[1];
      if (Jb) {
        Jb[2 * i] = lt[0];
        Jb[2 * i + 1] = lt[1];
      }
    }
    if (!J) continue;
    kin.PointJacobianCompact(link_, mount_from_link * o.p_in_link, Jc.data());
    Jr.noalias() = (dr_dp * cam_from_mount_.R) * Jc;
    ScatterRows(Jr.data(), k, 0, cols, n, J + 2 * i * std::size_t(n));
  }
  double* const blocks[2] = {J, Jb};
  const int block_cols[2] = {n, 1};
  WhitenAndRobustify(points_, groups_, residuals, blocks, block_cols, 2);
  return true;
}

FrameCalibrationCost::FrameCalibrationCost(const kinematics::RoverModel& model,
                                           const Rigid3d& cam_from_mount_nominal,
                                           std::vector<LinkPoint> points,
                                           std::vector<CorrelatedPoints> groups)
    : kin_(model),
      cam_from_mount_nominal_(cam_from_mount_nominal),
      points_(std::move(points)),
      groups_(std::move(groups)),
      at_(std::size_t(model.num_states()), 0.0) {
  set_num_residuals(int(2 * points_.size()));
  mutable_parameter_block_sizes()->push_back(model.num_states());
  mutable_parameter_block_sizes()->push_back(model.num_states());
  mutable_parameter_block_sizes()->push_back(3);
  mutable_parameter_block_sizes()->push_back(3);
}

Rigid3d FrameCalibrationCost::Pose(double const* const* parameters) const {
  const int n = kin_.num_states();
  for (int s = 0; s < n; ++s) at_[std::size_t(s)] = parameters[0][s] + parameters[1][s];
  if (!kin_.Matches(at_.data())) kin_.Update(at_.data());
  Rigid3d cam_from_mount;
  cam_from_mount.R = kinematics::RotationFromAngleAxis(
                         Vec3d(parameters[2][0], parameters[2][1], parameters[2][2])) *
                     cam_from_mount_nominal_.R;
  cam_from_mount.t =
      cam_from_mount_nominal_.t + Vec3d(parameters[3][0], parameters[3][1], parameters[3][2]);
  return cam_from_mount;
}

bool FrameCalibrationCost::Evaluate(double const* const* parameters, double* residuals,
                                    double** jacobians) const {
  const int n = kin_.num_states();
  const Vec3d w(parameters[2][0], parameters[2][1], parameters[2][2]);
  const Rigid3d cam_from_mount = Pose(parameters);
  const bool want_J = jacobians && (jacobians[0] || jacobians[1] || jacobians[2] || jacobians[3]);
  const Mat3d Jl = want_J ? kinematics::LeftJacobianSO3(w) : Mat3d::Identity();
  using Mat3k = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor, 3, kMaxStates>;
  Mat3k Jc;
  Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor, 2, kMaxStates + 6> Jr;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const LinkPoint& o = points_[i];
    const Rigid3d& mount_from_link = kin_.mount_from_link(o.link);
    const Vec3d p_in_mount = mount_from_link * o.p_in_link;
    const Vec3d Rp = cam_from_mount.R * p_in_mount;
    const Vec3d p_in_cam = Rp + cam_from_mount.t;
    if (!(p_in_cam.squaredNorm() > 0)) return false;
    double* r = residuals + 2 * i;
    if (!want_J) {
      SphereResidual(o, p_in_cam, r, nullptr);
      continue;
    }
    Mat23d dr_dp;
    SphereResidual(o, p_in_cam, r, &dr_dp);
    const std::vector<int>& cols = kin_.link_states(o.link);
    const int k = int(cols.size());
    Jc.resize(3, k);
    Jr.resize(2, k + 6);
    kin_.PointJacobianCompact(o.link, p_in_mount, Jc.data());
    Jr.leftCols(k).noalias() = (dr_dp * cam_from_mount.R) * Jc;
    Mat3d skew;
    skew << 0, -Rp[2], Rp[1], Rp[2], 0, -Rp[0], -Rp[1], Rp[0], 0;
    Jr.middleCols(k, 3).noalias() = -(dr_dp * skew) * Jl;
    Jr.rightCols(3) = dr_dp;
    for (int b = 0; b < 2; ++b)  // state and offsets: the same columns
      if (jacobians[b])
        ScatterRows(Jr.data(), k + 6, 0, cols, n, jacobians[b] + 2 * i * std::size_t(n));
    for (int b = 2; b < 4; ++b) {
      if (!jacobians[b]) continue;
      double* Ji = jacobians[b] + 6 * i;
      for (int c = 0; c < 3; ++c) {
        Ji[c] = Jr(0, k + 3 * (b - 2) + c);
        Ji[3 + c] = Jr(1, k + 3 * (b - 2) + c);
      }
    }
  }
  // The groups' joint whitening, then the robust losses, on every block's rows.
  double* const blocks[4] = {want_J ? jacobians[0] : nullptr, want_J ? jacobians[1] : nullptr,
                             want_J ? jacobians[2] : nullptr, want_J ? jacobians[3] : nullptr};
  const int block_cols[4] = {n, n, 3, 3};
  WhitenAndRobustify(points_, groups_, residuals, blocks, block_cols, 4);
  return true;
}

bool FrameCalibrationCost::PointResiduals(double const* const* parameters,
                                          double* residuals) const {
  const Rigid3d cam_from_mount = Pose(parameters);
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const LinkPoint& o = points_[i];
    const Vec3d p_in_cam = cam_from_mount * (kin_.mount_from_link(o.link) * o.p_in_link);
    if (!(p_in_cam.squaredNorm() > 0)) return false;
    SphereResidual(o, p_in_cam, residuals + 2 * i, nullptr);
  }
  return true;
}

bool FrameCalibrationCost::WhitenTangentRows(double const* const* parameters, double* rows,
                                             int cols) const {
  std::vector<double> r(2 * points_.size());
  if (!PointResiduals(parameters, r.data())) return false;
  for (std::size_t i = 0; i < points_.size(); ++i) {  // each point's own whitening first
    Eigen::Map<Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor>> Ji(
        rows + 2 * i * std::size_t(cols), 2, cols);
    Ji = points_[i].sqrt_info * Ji;
  }
  double* const blocks[1] = {rows};
  WhitenAndRobustify(points_, groups_, r.data(), blocks, &cols, 1);
  return true;
}

WheelFlowCost::WheelFlowCost(std::shared_ptr<KinematicsCache> kin,
                             std::shared_ptr<KinematicsCache> kin_prev,
                             const Rigid3d& cam_from_mount, int wheel_joint,
                             std::vector<FlowObservation> tracks)
    : kin_(std::move(kin)),
      kin_prev_(std::move(kin_prev)),
      cam_from_mount_(cam_from_mount),
      mount_from_cam_(cam_from_mount.Inverse()),
      joint_(wheel_joint),
      tracks_(std::move(tracks)) {
  const kinematics::RoverModel& m = kin_->model();
  link_ = m.joint_child_link[std::size_t(joint_)];
  set_num_residuals(int(2 * tracks_.size()));
  mutable_parameter_block_sizes()->push_back(m.num_states());
  mutable_parameter_block_sizes()->push_back(m.num_states());
}

bool WheelFlowCost::Evaluate(double const* const* parameters, double* residuals,
                             double** jacobians) const {
  const KinematicsJacobian& kin = kin_->At(parameters[0]);
  const KinematicsJacobian& prev = kin_prev_->At(parameters[1]);
  const int n = kin.num_states();
  const Rigid3d& mount_from_link = kin.mount_from_link(link_);
  const Rigid3d& mount_from_link_prev = prev.mount_from_link(link_);
  const Rigid3d cam_from_link = cam_from_mount_ * mount_from_link;
  // The camera centre in the previous link frame, and the bearing rotation into it.
  const Rigid3d link_prev_from_cam = (cam_from_mount_ * mount_from_link_prev).Inverse();
  const Mat3d R_link_prev_from_mount = mount_from_link_prev.R.transpose();
  const bool want_J = jacobians && (jacobians[0] || jacobians[1]);
  // Only the states on the wheel's chain have non-zero columns, in both blocks.
  const std::vector<int>& cols = kin.link_states(link_);
  const int k = int(cols.size());
  using Mat3k = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor, 3, kMaxStates>;
  Mat3k Jc(3, k), Jq(3, k), dm(3, k);
  Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor, 2, 2 * kMaxStates> Jr(2, 2 * k);
  const Vec3d o = link_prev_from_cam.t;
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    const FlowObservation& obs = tracks_[i];
    // The material point m: where the previous ray meets the cylinder (near side).
    const Vec3d d = link_prev_from_cam.R * obs.bearing_prev;
    const double qa = d[1] * d[1] + d[2] * d[2];
    const double qb = o[1] * d[1] + o[2] * d[2];
    const double qc = o[1] * o[1] + o[2] * o[2] - obs.radius * obs.radius;
    const double disc = qb * qb - qa * qc;
    if (!(qa > 1e-12) || !(disc >= 0)) return false;
    const double s = (-qb - std::sqrt(disc)) / qa;
    if (!(s > 0)) return false;
    const Vec3d m = o + s * d;
    const Vec3d p_in_cam = cam_from_link * m;
    double* r = residuals + 2 * i;
    if (!want_J) {
      SphereResidual(obs, p_in_cam, r, nullptr);
      RobustifyInPlace(obs.robust_scale, r, nullptr, 0);
      continue;
    }
    Mat23d dr_dp;
    SphereResidual(obs, p_in_cam, r, &dr_dp);
    const Mat23d dr_dpm = dr_dp * cam_from_mount_.R;
    kin.PointJacobianCompact(link_, mount_from_link * m, Jc.data());
    Jr.leftCols(k).noalias() = dr_dpm * Jc;
    // d m / d prev_state: the hit q = c + s d is fixed in the mount frame while the link moves
    // (m = link_from_mount q, so dm = -R^T J_q dx), and s slides so that m stays on the
    // cylinder (g . dm = 0 with g = (0, m_y, m_z)); dm/ds = d.
    prev.PointJacobianCompact(link_, mount_from_link_prev * m, Jq.data());
    dm.noalias() = -(R_link_prev_from_mount * Jq);
    const double g_ds = m[1] * d[1] + m[2] * d[2];
    if (!(std::abs(g_ds) > 1e-12)) return false;
    for (int c = 0; c < k; ++c) {
      const double ds = -(m[1] * dm(1, c) + m[2] * dm(2, c)) / g_ds;
      dm.col(c) += d * ds;
    }
    const Mat23d dr_dm = dr_dpm * mount_from_link.R;
    Jr.rightCols(k).noalias() = dr_dm * dm;
    RobustifyInPlace(obs.robust_scale, r, Jr.data(), 2 * k);
    for (int b = 0; b < 2; ++b)
      if (jacobians[b])
        ScatterRows(Jr.data(), 2 * k, b * k, cols, n, jacobians[b] + 2 * i * std::size_t(n));
  }
  return true;
}

GaussianPriorCost::GaussianPriorCost(Eigen::VectorXd mean, Eigen::MatrixXd sqrt_info)
    : mean_(std::move(mean)), sqrt_info_(std::move(sqrt_info)) {
  set_num_residuals(int(sqrt_info_.rows()));
  mutable_parameter_block_sizes()->push_back(int(mean_.size()));
}

bool GaussianPriorCost::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  const int n = int(mean_.size());
  const Eigen::Map<const Eigen::VectorXd> x(parameters[0], n);
  Eigen::Map<Eigen::VectorXd>(residuals, sqrt_info_.rows()) = sqrt_info_ * (x - mean_);
  if (jacobians && jacobians[0])
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        jacobians[0], sqrt_info_.rows(), n) = sqrt_info_;
  return true;
}

ProcessCost::ProcessCost(Eigen::VectorXd delta, Eigen::VectorXd sigma)
    : delta_(std::move(delta)), sigma_(std::move(sigma)) {
  set_num_residuals(int(delta_.size()));
  mutable_parameter_block_sizes()->push_back(int(delta_.size()));
  mutable_parameter_block_sizes()->push_back(int(delta_.size()));
}

bool ProcessCost::Evaluate(double const* const* parameters, double* residuals,
                           double** jacobians) const {
  const int n = int(delta_.size());
  for (int i = 0; i < n; ++i)
    residuals[i] = (parameters[0][i] - parameters[1][i] - delta_[i]) / sigma_[i];
  for (int b = 0; b < 2; ++b) {
    if (!jacobians || !jacobians[b]) continue;
    std::fill(jacobians[b], jacobians[b] + n * n, 0.0);
    for (int i = 0; i < n; ++i) jacobians[b][i * n + i] = (b == 0 ? 1.0 : -1.0) / sigma_[i];
  }
  return true;
}

bool RayCylinder(const Rigid3d& cam_from_frame, const Vec3d& bearing_in_cam, double radius,
                 Vec3d* p_in_frame, bool* grazing) {
  const Rigid3d frame_from_cam = cam_from_frame.Inverse();
  const Vec3d o = frame_from_cam.t;
  const Vec3d d = frame_from_cam.R * bearing_in_cam.normalized();
  const double a = d[1] * d[1] + d[2] * d[2];
  if (grazing) *grazing = false;
  if (!(a > 1e-12)) return false;
  const double b = o[1] * d[1] + o[2] * d[2];
  const double c = o[1] * o[1] + o[2] * o[2] - radius * radius;
  const double disc = b * b - a * c;
  double s;
  if (disc >= 0) {
    s = (-b - std::sqrt(disc)) / a;  // the near side
  } else {
    s = -b / a;  // closest approach
    if (grazing) *grazing = true;
  }
  if (!(s > 0)) return false;
  Vec3d p = o + s * d;
  if (disc < 0) {
    const double rho = std::hypot(p[1], p[2]);
    if (rho > 0) {
      p[1] *= radius / rho;
      p[2] *= radius / rho;
    }
  }
  *p_in_frame = p;
  return true;
}

}  // namespace optikin::estimate

// The residuals of the per-frame problem (docs/estimation.md), as Ceres cost functions with
// analytic Jacobians. Every residual is a tangent-plane error on the unit sphere (or a prior),
// whitened by the measurement's own covariance; robust ones use a Cauchy loss applied per
// measurement inside the block, so one block can carry all the points of a link.
#pragma once

#include <ceres/cost_function.h>

#include <memory>
#include <vector>

#include "optikin/camera/sphere.h"
#include "optikin/estimate/kinematics_jacobian.h"
#include "optikin/measure/measurement.h"

namespace optikin::estimate {

// The kinematics of the state a problem is evaluated at, shared by its cost functions and
// recomputed only when the state changes. Not thread safe: a problem using it is solved on one
// thread.
class KinematicsCache {
 public:
  explicit KinematicsCache(const kinematics::RoverModel& model) : kin_(model) {}
  const KinematicsJacobian& At(const double* state) {
    if (!kin_.Matches(state)) kin_.Update(state);
    return kin_;
  }
  const kinematics::RoverModel& model() const { return kin_.model(); }

 private:
  KinematicsJacobian kin_;
};

// A measured bearing, ready for a residual: r = sqrt_info * basis^T p / |p|.
struct SphereObservation {
  Mat32d basis = Mat32d::Identity();    // tangent basis at the measured bearing
  Mat2d sqrt_info = Mat2d::Identity();  // L with L^T L = cov_tangent^-1 [1/rad]
  double robust_scale = 0;              // Cauchy scale in whitened units; 0: plain least squares
};
// False when the covariance is not positive definite (or not finite).
bool MakeSphereObservation(const camera::BearingMeasurement& obs, double robust_scale,
                           SphereObservation* out);

// The whitened tangent error of a point p_in_cam seen as `o`: r = L B^T p / |p| (2 values), and
// its derivative with respect to p_in_cam (null skips it). The one definition of the bearing
// residual, shared by the per-frame estimator and the calibration solver.
inline void SphereResidual(const SphereObservation& o, const Vec3d& p_in_cam, double* r,
                           Mat23d* dr_dp) {
  const double norm = p_in_cam.norm();
  const Vec3d u = p_in_cam / norm;
  const Vec2d e = o.basis.transpose() * u;
  const Vec2d w = o.sqrt_info * e;
  r[0] = w[0];
  r[1] = w[1];
  if (dr_dp) {
    // L B^T (I - u u^T) / |p| = (A - (A u) u^T) / |p| with A = L B^T.
    const Mat23d A = o.sqrt_info * o.basis.transpose();
    *dr_dp = (A - w * u.transpose()) / norm;
  }
}

// Cauchy loss on one measurement's whitened residual, written into the residual itself:
// r' = r sqrt(rho(|r|^2) / |r|^2) with rho(s) = c^2 log(1 + s / c^2), so that |r'|^2 = rho, and
// its Jacobian J' = (g I + 2 g' r r^T) J. `J` is 2 x cols, row-major; null skips it.
void RobustifyInPlace(double scale, double* r, double* J, int cols);

// A point on a link seen as a bearing.
struct PointObservation : SphereObservation {
  Vec3d p_in_link = Vec3d::Zero();
  // With a frame's polar bias (LinkBearingsCost): the change of the unwhitened tangent error
  // per radian of bias, PolarBiasDirection(bearing). Zero: the point has no such bias.
  Vec2d polar_bias_tangent = Vec2d::Zero();
};

// A bearing seen `beta` radians further from the camera's optical axis (+z) than it is moves
// by beta along this direction of its tangent basis: B^T of the unit tangent away from the
// axis. Zero on the axis itself.
Vec2d PolarBiasDirection(const Mat32d& basis, const Vec3d& bearing);

// Points of one cost whose tangent errors are correlated (a tag's corners share fitted edges),
// whitened together: their residual rows [2 first, 2 (first + count)), computed with each
// point's own sqrt_info set to the identity, are multiplied by `sqrt_info` (lower triangular,
// sqrt_info^T sqrt_info = cov^-1 for their joint 2 count x 2 count tangent covariance). Point
// i's two rows are then its innovation given the points before it in the group, and a robust
// loss acts on them as on an independent point's.
struct CorrelatedPoints {
  int first = 0;
  int count = 0;
  Eigen::MatrixXd sqrt_info;
};
// The whitening of `count` points from their joint tangent covariance; false when it is not
// positive definite (or not finite).
bool MakeCorrelatedPoints(int first, const Eigen::MatrixXd& cov, CorrelatedPoints* out);

// The tag corners among `points` (built from `measurements`, one to one, by the caller) that
// report cross-covariances with the tag's other corners (measure::Measurement::
// cov_tangent_next, cov_tangent_opposite): each
// tag's corners are moved together, in corner order, their own sqrt_info set to the identity,
// and returned as one group. A tag whose joint covariance is not positive definite keeps its
// corners independent. `measurements` is reordered with `points`.
template <typename Point>
std::vector<CorrelatedPoints> GroupTagCorners(
    std::vector<const measure::Measurement*>* measurements, std::vector<Point>* points);

// All the points seen on one link (tag corners, colour markers, correction markers).
// Parameter blocks: {state (N)}, and with `polar_bias` {state (N), beta (1)}: every point is
// then taken to be seen beta radians further from the optical axis than it is, its tangent
// error e + beta polar_bias_tangent (docs/estimation.md, "The frame's polar bias").
// Residuals: 2 per point.
class LinkBearingsCost : public ceres::CostFunction {
 public:
  LinkBearingsCost(std::shared_ptr<KinematicsCache> kin, const kinematics::Rigid3d& cam_from_mount,
                   int link, std::vector<PointObservation> points,
                   std::vector<CorrelatedPoints> groups = {}, bool polar_bias = false);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  const std::vector<PointObservation>& points() const { return points_; }
  // Gives every point without a robust loss (robust_scale 0) the Cauchy scale `c`; how many
  // it changed. (The tag corners, once their frame is found to hold an outlier.)
  int RobustifyPlainPoints(double c) {
    int changed = 0;
    for (PointObservation& o : points_)
      if (o.robust_scale == 0) {
        o.robust_scale = c;
        ++changed;
      }
    return changed;
  }

 private:
  std::shared_ptr<KinematicsCache> kin_;
  kinematics::Rigid3d cam_from_mount_;
  int link_;
  std::vector<PointObservation> points_;
  std::vector<CorrelatedPoints> groups_;
  bool polar_bias_;
};

// One frame of a calibration (docs/calibration.md): every point seen on the rover's links in the
// frame, with the camera pose and the joint zero offsets as unknowns beside the frame's state.
// The points are those of LinkBearingsCost, with the same residual; the kinematics are
// evaluated at state + offsets (a zero offset adds to its joint's value, as the model's own
// zero_offset does, so its columns are the state's), and the camera is
//   cam_from_mount = (Exp(w) R0, t0 + tau)
// around the nominal (R0, t0). Parameter blocks: {state (N), offsets (N), w (3), tau (3)}.
// Residuals: 2 per point. Each cost owns its kinematics, so blocks evaluate on any thread.
struct LinkPoint : PointObservation {
  int link = -1;
};
class FrameCalibrationCost : public ceres::CostFunction {
 public:
  FrameCalibrationCost(const kinematics::RoverModel& model,
                       const kinematics::Rigid3d& cam_from_mount_nominal,
                       std::vector<LinkPoint> points, std::vector<CorrelatedPoints> groups = {});
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  const std::vector<LinkPoint>& points() const { return points_; }
  const std::vector<CorrelatedPoints>& groups() const { return groups_; }
  // `rows` (2 per point, `cols` columns, row-major) is the derivative of the points' tangent-plane
  // errors (before any whitening) with respect to something that adds to them; on return it is
  // that of the residuals, whitened and through the robust losses as Evaluate has them at
  // `parameters`. (The calibrator's fixed errors of the tag corners, docs/calibration.md.) False
  // where Evaluate would fail.
  bool WhitenTangentRows(double const* const* parameters, double* rows, int cols) const;

 private:
  // The kinematics updated to state + offsets, and cam_from_mount, from the parameter blocks.
  kinematics::Rigid3d Pose(double const* const* parameters) const;
  // The points' residuals with each point's own whitening only (what the groups and the robust
  // losses then act on); false where a point falls on the camera centre.
  bool PointResiduals(double const* const* parameters, double* residuals) const;
  mutable KinematicsJacobian kin_;
  kinematics::Rigid3d cam_from_mount_nominal_;
  std::vector<LinkPoint> points_;
  std::vector<CorrelatedPoints> groups_;
  mutable std::vector<double> at_;  // state + offsets
};

// A tread point tracked from the previous frame: its previous bearing, which meets the wheel's
// cylinder (radius about the wheel link's x axis) at the material point.
struct FlowObservation : SphereObservation {
  Vec3d bearing_prev = Vec3d::UnitZ();  // unit, camera frame, previous frame
  double radius = 0;                    // [m]
};

// The flow tracks of one wheel. The material point is where the previous bearing meets the
// wheel's cylinder at prev_state; carried by the wheel to `state`, it must appear at this
// frame's bearing. Both states are parameters, so the point's uncertainty from the previous
// estimate (wheel angle, steering, axle) is accounted for by the problem's prior on prev_state.
// Parameter blocks: {state (N), prev_state (N)}. Residuals: 2 per track. Evaluate fails when a
// previous bearing misses the cylinder at the state it is asked about.
class WheelFlowCost : public ceres::CostFunction {
 public:
  WheelFlowCost(std::shared_ptr<KinematicsCache> kin, std::shared_ptr<KinematicsCache> kin_prev,
                const kinematics::Rigid3d& cam_from_mount, int wheel_joint,
                std::vector<FlowObservation> tracks);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::shared_ptr<KinematicsCache> kin_, kin_prev_;
  kinematics::Rigid3d cam_from_mount_, mount_from_cam_;
  int joint_, link_;
  std::vector<FlowObservation> tracks_;
};

// A Gaussian prior on one parameter block: r = sqrt_info (x - mean).
class GaussianPriorCost : public ceres::CostFunction {
 public:
  GaussianPriorCost(Eigen::VectorXd mean, Eigen::MatrixXd sqrt_info);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::VectorXd mean_;
  Eigen::MatrixXd sqrt_info_;
};

// The motion between two frames: r_i = (x_i - prev_i - delta_i) / sigma_i.
// Parameter blocks: {state (N), prev_state (N)}.
class ProcessCost : public ceres::CostFunction {
 public:
  ProcessCost(Eigen::VectorXd delta, Eigen::VectorXd sigma);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::VectorXd delta_, sigma_;
};

// Where a ray from the camera centre along bearing_in_cam first meets the cylinder of radius
// `radius` about the x axis of a frame `cam_from_frame`, in that frame. When the ray misses
// (grazing, by noise) the closest point of the ray, pushed out to the cylinder, is returned and
// `grazing` set. False when the ray runs along the axis or points away.
bool RayCylinder(const kinematics::Rigid3d& cam_from_frame, const Vec3d& bearing_in_cam,
                 double radius, Vec3d* p_in_frame, bool* grazing = nullptr);

}  // namespace optikin::estimate

#include "optikin/camera/sphere.h"

#include <cmath>

namespace optikin::camera {

Mat32d TangentBasis(const Vec3d& b) {
  int axis = 0;
  if (std::abs(b[1]) < std::abs(b[axis])) axis = 1;
  if (std::abs(b[2]) < std::abs(b[axis])) axis = 2;
  Vec3d e1 = Vec3d::Unit(axis);
  e1 = (e1 - e1.dot(b) * b).normalized();
  const Vec3d e2 = b.cross(e1);
  Mat32d B;
  B.col(0) = e1;
  B.col(1) = e2;
  return B;
}

bool TangentFromPixelJacobian(const Camera& camera, const Vec3d& b, const Mat32d& basis, Mat2d* M) {
  Vec2d uv;
  Mat23d J;
  if (!camera.Project(b, &uv, &J)) return false;
  const Mat2d JB = J * basis;  // pixel offset per tangent-plane offset [px/rad]
  const double det = JB.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-12 * JB.squaredNorm()) return false;
  *M = JB.inverse();
  return true;
}

bool PixelToBearing(const Camera& camera, const Vec2d& uv, const Mat2d& cov_px,
                    BearingMeasurement* out) {
  if (!cov_px.allFinite()) return false;
  Vec3d b;
  if (!camera.Unproject(uv, &b)) return false;
  const Mat32d B = TangentBasis(b);
  Mat2d M;
  if (!TangentFromPixelJacobian(camera, b, B, &M)) return false;
  out->bearing = b;
  out->tangent_basis = B;
  const Mat2d cov = M * cov_px * M.transpose();
  out->cov_tangent = 0.5 * (cov + cov.transpose());
  return true;
}

}  // namespace optikin::camera

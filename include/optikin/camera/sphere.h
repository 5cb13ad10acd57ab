// Measurement noise on the unit sphere.
//
// A bearing b is perturbed in its tangent plane: b' = normalize(b + B delta), with B = [e1 e2]
// the tangent basis of TangentBasis(b) and delta in radians (small-angle coordinates). A pixel
// covariance maps to the covariance of delta through the projection Jacobian restricted to the
// tangent plane: with M = (J_uv_p B)^-1, Sigma_delta = M Sigma_px M^T.
//
// The estimators' residuals use the same basis: r = B^T normalize(p_predicted), which is delta to
// first order, whitened by Sigma_delta^(-1/2) (docs/camera-models.md, "Noise on the sphere").
#pragma once

#include <cmath>

#include "optikin/camera/camera.h"

namespace optikin::camera {

// Orthonormal tangent basis at a unit bearing b, as the columns of a 3x2 matrix [e1 e2]:
// e1 is the coordinate axis least aligned with b, made orthogonal to b; e2 = b x e1, so
// (e1, e2, b) is right-handed. Deterministic for a given b.
Mat32d TangentBasis(const Vec3d& b);

// A bearing measurement with its uncertainty in the tangent plane at the bearing.
struct BearingMeasurement {
  Vec3d bearing = Vec3d::UnitZ();             // unit vector in the camera frame
  Mat32d tangent_basis = Mat32d::Identity();  // [e1 e2], from TangentBasis(bearing)
  Mat2d cov_tangent = Mat2d::Identity();      // covariance of delta [rad^2]
};

// Unprojects a pixel and maps its 2x2 pixel covariance [px^2] onto the sphere. False when the
// pixel is outside the valid region or the projection is singular there.
bool PixelToBearing(const Camera& camera, const Vec2d& uv, const Mat2d& cov_px,
                    BearingMeasurement* out);

// 2x2 map from a pixel offset to the tangent-plane offset delta at bearing b with basis B:
// delta = M d_uv. False where the projection is singular or b is outside the domain.
bool TangentFromPixelJacobian(const Camera& camera, const Vec3d& b, const Mat32d& basis, Mat2d* M);

// Tangent-plane error of a predicted point p (any scale, any scalar type) against a measured
// bearing with basis B: B^T p / |p|. Zero when p lies along the measured bearing.
template <typename T>
Vec2<T> TangentError(const Mat32d& basis, const Vec3<T>& p) {
  using std::sqrt;
  const T inv_norm = T(1) / sqrt(p.squaredNorm());
  return Vec2<T>(
      (T(basis(0, 0)) * p[0] + T(basis(1, 0)) * p[1] + T(basis(2, 0)) * p[2]) * inv_norm,
      (T(basis(0, 1)) * p[0] + T(basis(1, 1)) * p[1] + T(basis(2, 1)) * p[2]) * inv_norm);
}

}  // namespace optikin::camera

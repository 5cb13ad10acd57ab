// Pieces shared by the camera models: parameter checks, the radial-tangential distortion of
// OpenCV/Kalibr (`radtan`, `plumb_bob`) with its Jacobian and inverse, and small numeric helpers.
// Header-only and templated on the scalar so ceres::Jet flows through the forward maps.
#pragma once

#include <cmath>
#include <limits>
#include <string>

#include "optikin/core/types.h"

namespace optikin::camera {

// Checks a focal length and a principal point; returns "" when fine, else what is wrong.
template <typename Scalar>
std::string CheckPinholePart(Scalar fx, Scalar fy, Scalar cx, Scalar cy) {
  using std::isfinite;
  if (!(isfinite(fx) && isfinite(fy) && isfinite(cx) && isfinite(cy)))
    return "focal length and principal point must be finite numbers";
  if (!(fx > Scalar(0) && fy > Scalar(0))) return "focal lengths fx, fy must be positive";
  return "";
}

template <typename Scalar>
bool AllFinite(const Scalar* values, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(values[i])) return false;
  return true;
}

// Iteration tolerance for the inverse maps: a few ulps of the scalar type.
template <typename Scalar>
constexpr Scalar NewtonTolerance() {
  return Scalar(16) * std::numeric_limits<Scalar>::epsilon();
}

// Jacobian of the division models' projection (fx x / den + cx, fy y / den + cy) with respect to
// the point, given iden = 1 / den and dden = d den / d p (double sphere, unified, EUCM).
template <typename T>
Mat23<T> DivisionProjectionJacobian(const T& fx, const T& fy, const T& x, const T& y, const T& iden,
                                    const Vec3<T>& dden) {
  Mat23<T> J;
  const T iden2 = iden * iden;
  J.row(0) = (-fx * x * iden2) * dden.transpose();
  J.row(1) = (-fy * y * iden2) * dden.transpose();
  J(0, 0) += fx * iden;
  J(1, 1) += fy * iden;
  return J;
}

// Radial-tangential (Brown-Conrady) distortion of a point m on the normalised image plane, in
// OpenCV's coefficient order k1, k2, p1, p2, k3:
//   r2 = mx^2 + my^2, radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   dx = mx radial + 2 p1 mx my + p2 (r2 + 2 mx^2)
//   dy = my radial + p1 (r2 + 2 my^2) + 2 p2 mx my
// `d_md_d_m`, when given, receives the 2x2 Jacobian of the distorted point.
template <typename T, typename S>
Vec2<T> DistortRadTan(const S& k1, const S& k2, const S& p1, const S& p2, const S& k3,
                      const Vec2<T>& m, Mat2<T>* d_md_d_m = nullptr) {
  const T x = m[0], y = m[1];
  const T x2 = x * x, y2 = y * y, xy = x * y;
  const T r2 = x2 + y2;
  const T radial = T(1) + r2 * (T(k1) + r2 * (T(k2) + r2 * T(k3)));
  Vec2<T> md(x * radial + T(2) * T(p1) * xy + T(p2) * (r2 + T(2) * x2),
             y * radial + T(p1) * (r2 + T(2) * y2) + T(2) * T(p2) * xy);
  if (d_md_d_m) {
    // d radial / d r2
    const T dradial = T(k1) + r2 * (T(2) * T(k2) + T(3) * T(k3) * r2);
    const T drad_dx = T(2) * x * dradial, drad_dy = T(2) * y * dradial;
    (*d_md_d_m)(0, 0) = radial + x * drad_dx + T(2) * T(p1) * y + T(6) * T(p2) * x;
    (*d_md_d_m)(0, 1) = x * drad_dy + T(2) * T(p1) * x + T(2) * T(p2) * y;
    (*d_md_d_m)(1, 0) = y * drad_dx + T(2) * T(p1) * x + T(2) * T(p2) * y;
    (*d_md_d_m)(1, 1) = radial + y * drad_dy + T(6) * T(p1) * y + T(2) * T(p2) * x;
  }
  return md;
}

// Inverse of DistortRadTan by Newton's method from m = md. Returns false when it does not
// converge (a pixel outside the region where the distortion is invertible).
template <typename Scalar>
bool UndistortRadTan(Scalar k1, Scalar k2, Scalar p1, Scalar p2, Scalar k3, const Vec2<Scalar>& md,
                     Vec2<Scalar>* m) {
  if (k1 == Scalar(0) && k2 == Scalar(0) && p1 == Scalar(0) && p2 == Scalar(0) && k3 == Scalar(0)) {
    *m = md;
    return true;
  }
  Vec2<Scalar> x = md;
  const Scalar tol = NewtonTolerance<Scalar>() * (Scalar(1) + md.norm());
  for (int it = 0; it < 40; ++it) {
    Mat2<Scalar> J;
    const Vec2<Scalar> f = DistortRadTan(k1, k2, p1, p2, k3, x, &J) - md;
    const Scalar det = J.determinant();
    if (!(std::abs(det) > std::numeric_limits<Scalar>::min())) return false;
    const Vec2<Scalar> step = J.inverse() * f;
    x -= step;
    if (!std::isfinite(x[0]) || !std::isfinite(x[1])) return false;
    if (step.norm() <= tol) {
      *m = x;
      return true;
    }
  }
  // Accept a solution that is good to a few ulps even if the last step did not shrink below tol.
  const Vec2<Scalar> f = DistortRadTan(k1, k2, p1, p2, k3, x) - md;
  if (f.norm() <= Scalar(64) * tol) {
    *m = x;
    return true;
  }
  return false;
}

// Largest normalised radius r for which the radial part r (1 + k1 r^2 + k2 r^4 + k3 r^6) is still
// increasing, searched up to r_limit. Beyond it the distortion folds back and is not invertible.
template <typename Scalar>
Scalar RadialMonotonicLimit(Scalar k1, Scalar k2, Scalar k3, Scalar r_limit) {
  auto slope = [&](Scalar r) {
    const Scalar r2 = r * r;
    return Scalar(1) + r2 * (Scalar(3) * k1 + r2 * (Scalar(5) * k2 + r2 * Scalar(7) * k3));
  };
  const int n = 4000;
  Scalar prev = 0;
  for (int i = 1; i <= n; ++i) {
    const Scalar r = r_limit * Scalar(i) / Scalar(n);
    if (!(slope(r) > Scalar(0))) {
      Scalar lo = prev, hi = r;  // bisect the sign change
      for (int b = 0; b < 60; ++b) {
        const Scalar mid = Scalar(0.5) * (lo + hi);
        (slope(mid) > Scalar(0) ? lo : hi) = mid;
      }
      return lo;
    }
    prev = r;
  }
  return r_limit;
}

}  // namespace optikin::camera

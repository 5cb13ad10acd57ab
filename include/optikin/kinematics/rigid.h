// Rigid transforms b_from_a (docs/conventions.md), templated on the scalar so ceres::Jet flows
// through forward kinematics.
#pragma once

#include <cmath>

#include "optikin/core/types.h"

namespace optikin::kinematics {

// p_in_b = R * p_in_a + t for a transform named b_from_a.
template <typename T>
struct Rigid3 {
  Mat3<T> R = Mat3<T>::Identity();
  Vec3<T> t = Vec3<T>::Zero();

  static Rigid3 Identity() { return Rigid3(); }

  Vec3<T> operator*(const Vec3<T>& p) const { return R * p + t; }
  // c_from_a = c_from_b * b_from_a
  Rigid3 operator*(const Rigid3& b_from_a) const {
    Rigid3 out;
    out.R = R * b_from_a.R;
    out.t = R * b_from_a.t + t;
    return out;
  }
  Rigid3 Inverse() const {
    Rigid3 out;
    out.R = R.transpose();
    out.t = -(out.R * t);
    return out;
  }
  template <typename U>
  Rigid3<U> Cast() const {
    Rigid3<U> out;
    out.R = R.template cast<U>();
    out.t = t.template cast<U>();
    return out;
  }
};

using Rigid3d = Rigid3<double>;

// Rotation by `angle` [rad] about the unit `axis` (Rodrigues). Smooth in angle for Jets.
template <typename T>
Mat3<T> RotationAboutAxis(const Vec3d& axis, const T& angle) {
  using std::cos;
  using std::sin;
  const T c = cos(angle), s = sin(angle), v = T(1) - c;
  const T x(axis[0]), y(axis[1]), z(axis[2]);
  Mat3<T> R;
  R << c + x * x * v, x * y * v - z * s, x * z * v + y * s,  //
      y * x * v + z * s, c + y * y * v, y * z * v - x * s,   //
      z * x * v - y * s, z * y * v + x * s, c + z * z * v;
  return R;
}

// Rotation from an angle-axis vector w (direction = axis, norm = angle [rad]); exact at w = 0.
template <typename T>
Mat3<T> RotationFromAngleAxis(const Vec3<T>& w) {
  using std::sqrt;
  const T theta2 = w.squaredNorm();
  if (theta2 < T(1e-24)) {
    Mat3<T> R = Mat3<T>::Identity();  // first order: I + [w]x
    R(0, 1) = -w[2];
    R(0, 2) = w[1];
    R(1, 0) = w[2];
    R(1, 2) = -w[0];
    R(2, 0) = -w[1];
    R(2, 1) = w[0];
    return R;
  }
  const T theta = sqrt(theta2);
  using std::cos;
  using std::sin;
  const T c = cos(theta), s = sin(theta), v = T(1) - c;
  const Vec3<T> a = w / theta;
  Mat3<T> R;
  R << c + a[0] * a[0] * v, a[0] * a[1] * v - a[2] * s, a[0] * a[2] * v + a[1] * s,  //
      a[1] * a[0] * v + a[2] * s, c + a[1] * a[1] * v, a[1] * a[2] * v - a[0] * s,   //
      a[2] * a[0] * v - a[1] * s, a[2] * a[1] * v + a[0] * s, c + a[2] * a[2] * v;
  return R;
}

// The left Jacobian of SO(3) at w: Exp(w + e) = Exp(J_l(w) e) Exp(w) to first order in e, so
// d (Exp(w) v) / dw = -[Exp(w) v]x J_l(w). Series near w = 0.
inline Mat3d LeftJacobianSO3(const Vec3d& w) {
  const double theta2 = w.squaredNorm();
  Mat3d K;
  K << 0, -w[2], w[1], w[2], 0, -w[0], -w[1], w[0], 0;
  double a, b;  // J = I + a K + b K^2
  if (theta2 < 1e-8) {
    a = 0.5 - theta2 / 24;
    b = 1.0 / 6 - theta2 / 120;
  } else {
    const double theta = std::sqrt(theta2);
    a = (1 - std::cos(theta)) / theta2;
    b = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Mat3d::Identity() + a * K + b * K * K;
}

// Angle-axis vector of a rotation matrix (inverse of RotationFromAngleAxis), for double.
Vec3d AngleAxisFromRotation(const Mat3d& R);

}  // namespace optikin::kinematics

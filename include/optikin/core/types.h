// Small fixed-size Eigen aliases shared by every layer. Templated on the scalar so the same
// code runs with float, double and ceres::Jet.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>

namespace optikin {

template <typename T>
using Vec2 = Eigen::Matrix<T, 2, 1>;
template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Mat2 = Eigen::Matrix<T, 2, 2>;
template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;
template <typename T>
using Mat23 = Eigen::Matrix<T, 2, 3>;
template <typename T>
using Mat32 = Eigen::Matrix<T, 3, 2>;

using Vec2d = Vec2<double>;
using Vec3d = Vec3<double>;
using Mat2d = Mat2<double>;
using Mat3d = Mat3<double>;
using Mat23d = Mat23<double>;
using Mat32d = Mat32<double>;

// Time stamps are int64 nanoseconds everywhere (docs/conventions.md).
using TimestampNs = std::int64_t;

constexpr double kPi = 3.14159265358979323846;
constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }
constexpr double RadToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace optikin

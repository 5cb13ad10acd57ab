// Pinhole camera with radial-tangential (Brown-Conrady) distortion: OpenCV's default model with
// five coefficients, Kalibr `pinhole-radtan`, ROS `plumb_bob`.
//
//   m = (x / z, y / z),  md = radtan(m; k1, k2, p1, p2, k3),  u = fx mdx + cx, v = fy mdy + cy
//
// Domain: z > 0 and |m| below the radius where the radial distortion stops increasing.
// Parameters: fx, fy, cx, cy [px], k1, k2, p1, p2, k3 (OpenCV order).
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "optikin/camera/model_common.h"

namespace optikin::camera {

template <typename Scalar_ = double>
class PinholeRadTanT {
 public:
  using Scalar = Scalar_;
  static constexpr int kNumParams = 9;
  static constexpr const char* kName = "pinhole_radtan";
  static constexpr std::array<const char*, kNumParams> kParamNames = {"fx", "fy", "cx", "cy", "k1",
                                                                      "k2", "p1", "p2", "k3"};
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  PinholeRadTanT() {
    params_ << 1, 1, 0, 0, 0, 0, 0, 0, 0;
    Update();
  }
  explicit PinholeRadTanT(const Params& params) : params_(params) { Update(); }
  const Params& params() const { return params_; }

  template <typename T>
  bool Project(const Vec3<T>& p_in_cam, Vec2<T>* uv, Mat23<T>* d_uv_d_p = nullptr) const {
    const T& x = p_in_cam[0];
    const T& y = p_in_cam[1];
    const T& z = p_in_cam[2];
    if (!(z > T(0))) return false;
    const T iz = T(1) / z;
    const Vec2<T> m(x * iz, y * iz);
    if (!(m.squaredNorm() <= T(max_m2_))) return false;
    Mat2<T> J = Mat2<T>::Identity();
    const Vec2<T> md = DistortRadTan(params_[4], params_[5], params_[6], params_[7], params_[8], m,
                                     d_uv_d_p ? &J : nullptr);
    const T fx(params_[0]), fy(params_[1]);
    (*uv) << fx * md[0] + T(params_[2]), fy * md[1] + T(params_[3]);
    if (d_uv_d_p) {
      Mat23<T> J_m_p;
      J_m_p << iz, T(0), -m[0] * iz, T(0), iz, -m[1] * iz;
      Mat2<T> F = Mat2<T>::Zero();
      F(0, 0) = fx;
      F(1, 1) = fy;
      *d_uv_d_p = F * J * J_m_p;
    }
    return true;
  }

  bool Unproject(const Vec2<Scalar>& uv, Vec3<Scalar>* bearing) const {
    const Vec2<Scalar> md((uv[0] - params_[2]) / params_[0], (uv[1] - params_[3]) / params_[1]);
    if (!std::isfinite(md[0]) || !std::isfinite(md[1])) return false;
    Vec2<Scalar> m;
    if (!UndistortRadTan(params_[4], params_[5], params_[6], params_[7], params_[8], md, &m))
      return false;
    if (!(m.squaredNorm() <= max_m2_)) return false;
    *bearing = Vec3<Scalar>(m[0], m[1], Scalar(1)).normalized();
    return true;
  }

  std::string Validate() const {
    std::string e = CheckPinholePart(params_[0], params_[1], params_[2], params_[3]);
    if (!e.empty()) return e;
    if (!AllFinite(params_.data() + 4, 5)) return "distortion coefficients must be finite";
    return "";
  }

 private:
  void Update() {
    // A pinhole cannot see 90 degrees off axis; 1e3 (89.94 deg) bounds the search.
    const Scalar r_max = RadialMonotonicLimit(params_[4], params_[5], params_[8], Scalar(1e3));
    max_m2_ = r_max * r_max;
  }

  Params params_;
  Scalar max_m2_ = std::numeric_limits<Scalar>::infinity();
};

using PinholeRadTan = PinholeRadTanT<double>;

}  // namespace optikin::camera

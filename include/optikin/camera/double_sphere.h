// Double Sphere model (Usenko, Demmel, Cremers 2018): Kalibr `ds`, Basalt `ds`.
//
//   d1 = |p|,  k = xi d1 + z,  d2 = sqrt(x^2 + y^2 + k^2)
//   u = fx x / (alpha d2 + (1 - alpha) k) + cx,  v likewise
//
// Domain: z > -w2 d1 with w1 = alpha <= 1/2 ? alpha / (1 - alpha) : (1 - alpha) / alpha and
// w2 = (w1 + xi) / sqrt(2 w1 xi + xi^2 + 1). Parameters: fx, fy, cx, cy [px], xi, alpha.
#pragma once

#include <array>
#include <cmath>
#include <string>

#include "optikin/camera/model_common.h"

namespace optikin::camera {

template <typename Scalar_ = double>
class DoubleSphereT {
 public:
  using Scalar = Scalar_;
  static constexpr int kNumParams = 6;
  static constexpr const char* kName = "double_sphere";
  static constexpr std::array<const char*, kNumParams> kParamNames = {"fx", "fy", "cx",
                                                                      "cy", "xi", "alpha"};
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  DoubleSphereT() { params_ << 1, 1, 0, 0, 0, 0.5; }
  explicit DoubleSphereT(const Params& params) : params_(params) {}
  const Params& params() const { return params_; }

  template <typename T>
  bool Project(const Vec3<T>& p_in_cam, Vec2<T>* uv, Mat23<T>* d_uv_d_p = nullptr) const {
    using std::sqrt;
    const T& x = p_in_cam[0];
    const T& y = p_in_cam[1];
    const T& z = p_in_cam[2];
    const T fx(params_[0]), fy(params_[1]), cx(params_[2]), cy(params_[3]);
    const T xi(params_[4]), alpha(params_[5]);
    const T r2 = x * x + y * y;
    const T d1_2 = r2 + z * z;
    if (!(d1_2 > T(0))) return false;
    const T d1 = sqrt(d1_2);
    const T k = xi * d1 + z;
    const T d2 = sqrt(r2 + k * k);
    const T den = alpha * d2 + (T(1) - alpha) * k;
    const T w1 = alpha <= T(0.5) ? alpha / (T(1) - alpha) : (T(1) - alpha) / alpha;
    const T w2 = (w1 + xi) / sqrt(T(2) * w1 * xi + xi * xi + T(1));
    if (!(z > -w2 * d1) || !(den > T(0))) return false;
    const T iden = T(1) / den;
    (*uv) << fx * x * iden + cx, fy * y * iden + cy;
    if (d_uv_d_p) {
      // d k / d p = xi p / d1 + e_z;  d d2 / d p = (x, y, 0) / d2 + (k / d2) d k / d p
      const Vec3<T> dk(xi * x / d1, xi * y / d1, xi * z / d1 + T(1));
      const Vec3<T> dd2 = Vec3<T>(x / d2, y / d2, T(0)) + (k / d2) * dk;
      const Vec3<T> dden = alpha * dd2 + (T(1) - alpha) * dk;
      *d_uv_d_p = DivisionProjectionJacobian(fx, fy, x, y, iden, dden);
    }
    return true;
  }

  bool Unproject(const Vec2<Scalar>& uv, Vec3<Scalar>* bearing) const {
    const Scalar xi = params_[4], alpha = params_[5];
    const Scalar mx = (uv[0] - params_[2]) / params_[0];
    const Scalar my = (uv[1] - params_[3]) / params_[1];
    const Scalar r2 = mx * mx + my * my;
    if (!std::isfinite(r2)) return false;
    if (alpha > Scalar(0.5) && !(r2 <= Scalar(1) / (Scalar(2) * alpha - Scalar(1)))) return false;
    const Scalar mz =
        (Scalar(1) - alpha * alpha * r2) /
        (alpha * std::sqrt(Scalar(1) - (Scalar(2) * alpha - Scalar(1)) * r2) + Scalar(1) - alpha);
    const Scalar disc = mz * mz + (Scalar(1) - xi * xi) * r2;
    if (!(disc >= Scalar(0))) return false;
    const Scalar s = (mz * xi + std::sqrt(disc)) / (mz * mz + r2);
    Vec3<Scalar> b(s * mx, s * my, s * mz - xi);
    const Scalar n = b.norm();
    if (!(n > Scalar(0)) || !std::isfinite(n)) return false;
    *bearing = b / n;
    return true;
  }

  std::string Validate() const {
    std::string e = CheckPinholePart(params_[0], params_[1], params_[2], params_[3]);
    if (!e.empty()) return e;
    if (!AllFinite(params_.data() + 4, 2)) return "xi and alpha must be finite";
    if (!(params_[5] >= Scalar(0) && params_[5] <= Scalar(1))) return "alpha must lie in [0, 1]";
    if (!(params_[4] > Scalar(-1) && params_[4] < Scalar(1)))
      return "xi must lie in (-1, 1) for an invertible double sphere model";
    return "";
  }

 private:
  Params params_;
};

using DoubleSphere = DoubleSphereT<double>;

}  // namespace optikin::camera

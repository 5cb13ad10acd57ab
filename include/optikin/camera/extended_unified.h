// Extended Unified camera model (Khomutenko, Garcia, Martinet 2016): Kalibr `eucm`, Basalt `eucm`.
//
//   rho = sqrt(beta (x^2 + y^2) + z^2)
//   u = fx x / (alpha rho + (1 - alpha) z) + cx,  v likewise
//
// Domain: z > -w rho with w = alpha <= 1/2 ? alpha / (1 - alpha) : (1 - alpha) / alpha.
// Parameters: fx, fy, cx, cy [px], alpha in [0, 1], beta > 0.
#pragma once

#include <array>
#include <cmath>
#include <string>

#include "optikin/camera/model_common.h"

namespace optikin::camera {

template <typename Scalar_ = double>
class ExtendedUnifiedT {
 public:
  using Scalar = Scalar_;
  static constexpr int kNumParams = 6;
  static constexpr const char* kName = "extended_unified";
  static constexpr std::array<const char*, kNumParams> kParamNames = {"fx", "fy",    "cx",
                                                                      "cy", "alpha", "beta"};
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  ExtendedUnifiedT() { params_ << 1, 1, 0, 0, 0.5, 1; }
  explicit ExtendedUnifiedT(const Params& params) : params_(params) {}
  const Params& params() const { return params_; }

  template <typename T>
  bool Project(const Vec3<T>& p_in_cam, Vec2<T>* uv, Mat23<T>* d_uv_d_p = nullptr) const {
    using std::sqrt;
    const T& x = p_in_cam[0];
    const T& y = p_in_cam[1];
    const T& z = p_in_cam[2];
    const T fx(params_[0]), fy(params_[1]), cx(params_[2]), cy(params_[3]);
    const T alpha(params_[4]), beta(params_[5]);
    const T rho2 = beta * (x * x + y * y) + z * z;
    if (!(rho2 > T(0))) return false;
    const T rho = sqrt(rho2);
    const T den = alpha * rho + (T(1) - alpha) * z;
    const T w = alpha <= T(0.5) ? alpha / (T(1) - alpha) : (T(1) - alpha) / alpha;
    if (!(z > -w * rho) || !(den > T(0))) return false;
    const T iden = T(1) / den;
    (*uv) << fx * x * iden + cx, fy * y * iden + cy;
    if (d_uv_d_p) {
      const Vec3<T> dden(alpha * beta * x / rho, alpha * beta * y / rho,
                         alpha * z / rho + (T(1) - alpha));
      *d_uv_d_p = DivisionProjectionJacobian(fx, fy, x, y, iden, dden);
    }
    return true;
  }

  bool Unproject(const Vec2<Scalar>& uv, Vec3<Scalar>* bearing) const {
    const Scalar alpha = params_[4], beta = params_[5];
    const Scalar mx = (uv[0] - params_[2]) / params_[0];
    const Scalar my = (uv[1] - params_[3]) / params_[1];
    const Scalar r2 = mx * mx + my * my;
    if (!std::isfinite(r2)) return false;
    const Scalar g = (Scalar(2) * alpha - Scalar(1)) * beta * r2;
    if (!(g <= Scalar(1))) return false;
    const Scalar mz = (Scalar(1) - beta * alpha * alpha * r2) /
                      (alpha * std::sqrt(Scalar(1) - g) + Scalar(1) - alpha);
    Vec3<Scalar> b(mx, my, mz);
    const Scalar n = b.norm();
    if (!(n > Scalar(0)) || !std::isfinite(n)) return false;
    *bearing = b / n;
    return true;
  }

  std::string Validate() const {
    std::string e = CheckPinholePart(params_[0], params_[1], params_[2], params_[3]);
    if (!e.empty()) return e;
    if (!AllFinite(params_.data() + 4, 2)) return "alpha and beta must be finite";
    if (!(params_[4] >= Scalar(0) && params_[4] <= Scalar(1))) return "alpha must lie in [0, 1]";
    if (!(params_[5] > Scalar(0))) return "beta must be positive";
    return "";
  }

 private:
  Params params_;
};

using ExtendedUnified = ExtendedUnifiedT<double>;

}  // namespace optikin::camera

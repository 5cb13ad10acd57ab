// Unified camera model (Geyer-Daniilidis / Mei), with Mei's optional radial-tangential
// distortion: Kalibr `omni` (+ `radtan` or `none`), OpenCV `omnidir`, Basalt `ucm`.
//
//   d = |p|,  m = (x, y) / (z + xi d),  md = radtan(m; k1, k2, p1, p2)
//   u = fx mdx + cx,  v = fy mdy + cy
//
// Domain: z > -w d with w = xi <= 1 ? xi : 1 / xi, and m inside the region where the distortion
// is invertible. Parameters: fx, fy, cx, cy [px], xi, k1, k2, p1, p2.
// Basalt writes the same model as (fx', fy', cx, cy, alpha) with alpha = xi / (1 + xi) and
// f' = f / (1 + xi); the readers convert (docs/camera-models.md).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "optikin/camera/model_common.h"

namespace optikin::camera {

template <typename Scalar_ = double>
class UnifiedT {
 public:
  using Scalar = Scalar_;
  static constexpr int kNumParams = 9;
  static constexpr const char* kName = "unified";
  static constexpr std::array<const char*, kNumParams> kParamNames = {"fx", "fy", "cx", "cy", "xi",
                                                                      "k1", "k2", "p1", "p2"};
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  UnifiedT() {
    params_ << 1, 1, 0, 0, 1, 0, 0, 0, 0;
    Update();
  }
  explicit UnifiedT(const Params& params) : params_(params) { Update(); }
  const Params& params() const { return params_; }
  bool has_distortion() const { return has_distortion_; }

  template <typename T>
  bool Project(const Vec3<T>& p_in_cam, Vec2<T>* uv, Mat23<T>* d_uv_d_p = nullptr) const {
    using std::sqrt;
    const T& x = p_in_cam[0];
    const T& y = p_in_cam[1];
    const T& z = p_in_cam[2];
    const T xi(params_[4]);
    const T n2 = x * x + y * y + z * z;
    if (!(n2 > T(0))) return false;
    const T d = sqrt(n2);
    const T w = xi <= T(1) ? xi : T(1) / xi;
    const T den = z + xi * d;
    if (!(z > -w * d) || !(den > T(0))) return false;
    const T iden = T(1) / den;
    const Vec2<T> m(x * iden, y * iden);
    if (!(m.squaredNorm() <= T(max_m2_))) return false;
    Mat2<T> J_md_m = Mat2<T>::Identity();
    const Vec2<T> md = has_distortion_
                           ? DistortRadTan(params_[5], params_[6], params_[7], params_[8],
                                           Scalar(0), m, d_uv_d_p ? &J_md_m : nullptr)
                           : m;
    (*uv) << T(params_[0]) * md[0] + T(params_[2]), T(params_[1]) * md[1] + T(params_[3]);
    if (d_uv_d_p) {
      // d m / d p = (I2 | 0) / den - m (e_z + xi p / d)^T / den
      const Vec3<T> dden(xi * x / d, xi * y / d, T(1) + xi * z / d);
      const Mat23<T> J_m_p = DivisionProjectionJacobian(T(1), T(1), x, y, iden, dden);
      Mat2<T> F = Mat2<T>::Zero();
      F(0, 0) = T(params_[0]);
      F(1, 1) = T(params_[1]);
      *d_uv_d_p = has_distortion_ ? Mat23<T>(F * J_md_m * J_m_p) : Mat23<T>(F * J_m_p);
    }
    return true;
  }

  bool Unproject(const Vec2<Scalar>& uv, Vec3<Scalar>* bearing) const {
    const Scalar xi = params_[4];
    const Vec2<Scalar> md((uv[0] - params_[2]) / params_[0], (uv[1] - params_[3]) / params_[1]);
    if (!std::isfinite(md[0]) || !std::isfinite(md[1])) return false;
    Vec2<Scalar> m = md;
    if (has_distortion_ &&
        !UndistortRadTan(params_[5], params_[6], params_[7], params_[8], Scalar(0), md, &m))
      return false;
    const Scalar r2 = m.squaredNorm();
    if (!(r2 <= max_m2_)) return false;
    const Scalar disc = Scalar(1) + (Scalar(1) - xi * xi) * r2;
    if (!(disc >= Scalar(0))) return false;
    const Scalar f = (xi + std::sqrt(disc)) / (Scalar(1) + r2);
    Vec3<Scalar> b(f * m[0], f * m[1], f - xi);
    const Scalar n = b.norm();
    if (!(n > Scalar(0))) return false;
    *bearing = b / n;
    return true;
  }

  std::string Validate() const {
    std::string e = CheckPinholePart(params_[0], params_[1], params_[2], params_[3]);
    if (!e.empty()) return e;
    if (!AllFinite(params_.data() + 4, 5))
      return "xi and the distortion coefficients must be finite";
    if (!(params_[4] >= Scalar(0))) return "xi must be non-negative";
    return "";
  }

 private:
  void Update() {
    has_distortion_ = params_[5] != Scalar(0) || params_[6] != Scalar(0) ||
                      params_[7] != Scalar(0) || params_[8] != Scalar(0);
    const Scalar xi = params_[4];
    // Undistorted domain: for xi > 1 the normalised radius is bounded by 1 / sqrt(xi^2 - 1).
    Scalar r_max = xi > Scalar(1) ? Scalar(1) / std::sqrt(xi * xi - Scalar(1))
                                  : std::numeric_limits<Scalar>::infinity();
    if (has_distortion_) {
      const Scalar search = std::isfinite(r_max) ? r_max : Scalar(1e3);
      r_max = std::min(r_max, RadialMonotonicLimit(params_[5], params_[6], Scalar(0), search));
    }
    max_m2_ = std::isfinite(r_max) ? r_max * r_max : std::numeric_limits<Scalar>::infinity();
  }

  Params params_;
  bool has_distortion_ = false;
  Scalar max_m2_ = std::numeric_limits<Scalar>::infinity();
};

using Unified = UnifiedT<double>;

}  // namespace optikin::camera

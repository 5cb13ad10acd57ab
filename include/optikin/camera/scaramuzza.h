// Scaramuzza omnidirectional model (OCamCalib, calib_results.txt), expressed in optikin's camera
// frame (x right, y down, z forward) and OpenCV pixel convention.
//
// A pixel (u, v) maps to sensor coordinates s = (sx, sy) through the affine part
//   v - cy = c sy + d sx,   u - cx = e sy + sx
// and to the ray (sx, sy, -pol(rho)), rho = |s|, pol(rho) = a0 + a1 rho + a2 rho^2 + ...
// (a0 < 0: OCamCalib's z axis points backwards; ours forwards, hence the sign).
//
// OCamCalib's own frame has x along rows and y along columns; the reader swaps them, so cx here
// is OCamCalib's `yc` (column) and cy its `xc` (row). OCamCalib's centre is 0-based ("C
// convention"), like OpenCV's.
//
// Unprojection is the closed form above. Projection inverts it exactly by Newton's method on
// z rho + n pol(rho) = 0 (n = sqrt(x^2 + y^2)), started from a table; it does not use OCamCalib's
// fitted `invpol`, whose fit error would break the round trip. Domain: rho <= rho_limit(), the
// smaller of the given sensor radius and the radius where the ray angle stops increasing.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "ceres/jet_fwd.h"
#include "optikin/camera/model_common.h"

namespace optikin::camera {

namespace internal {
template <typename T>
double ScalarPart(const T& v) {
  return static_cast<double>(v);
}
template <typename T, int N>
double ScalarPart(const ceres::Jet<T, N>& v) {
  return ScalarPart(v.a);
}
}  // namespace internal

template <typename Scalar_ = double>
class ScaramuzzaT {
 public:
  using Scalar = Scalar_;
  static constexpr const char* kName = "scaramuzza";

  struct Params {
    Scalar cx = 0, cy = 0;       // principal point [px], OpenCV convention
    Scalar c = 1, d = 0, e = 0;  // affine part (OCamCalib's c, d, e)
    std::vector<Scalar> pol;     // a0, a1, ... (pixels^-k), a0 < 0
    std::vector<Scalar> invpol;  // OCamCalib's fitted inverse, kept for reference and writing
    Scalar rho_max = 0;          // largest sensor radius in the image [px]; 0 = no bound
  };

  ScaramuzzaT() {
    params_.pol = {Scalar(-1)};
    Update();
  }
  explicit ScaramuzzaT(Params params) : params_(std::move(params)) { Update(); }
  const Params& params() const { return params_; }
  Scalar rho_limit() const { return rho_limit_; }
  // Largest angle off the optical axis in the domain [rad].
  Scalar max_theta() const { return psi_table_.empty() ? Scalar(0) : psi_table_.back(); }

  // Radius, in sensor coordinates, of the image corner farthest from the centre.
  static Scalar CornerRadius(const Params& p, int width, int height) {
    Scalar r = 0;
    for (int i = 0; i < 4; ++i) {
      const Scalar u = (i & 1) ? Scalar(width) - Scalar(0.5) : Scalar(-0.5);
      const Scalar v = (i & 2) ? Scalar(height) - Scalar(0.5) : Scalar(-0.5);
      r = std::max(r, SensorFromPixel(p, Vec2<Scalar>(u, v)).norm());
    }
    return r;
  }

  template <typename T>
  bool Project(const Vec3<T>& p_in_cam, Vec2<T>* uv, Mat23<T>* d_uv_d_p = nullptr) const {
    using std::atan2;
    using std::sqrt;
    if (psi_table_.size() < 2) return false;
    const T& x = p_in_cam[0];
    const T& y = p_in_cam[1];
    const T& z = p_in_cam[2];
    const T n2 = x * x + y * y;
    if (!(n2 + z * z > T(0))) return false;
    T sx, sy;
    Mat23<T> J_s_p = Mat23<T>::Zero();
    const T cx(params_.cx), cy(params_.cy), c(params_.c), d(params_.d), e(params_.e);
    if (n2 < T(1e-16) * z * z) {
      if (!(z > T(0))) return false;
      const T f0(-params_.pol[0]);
      sx = f0 * x / z;
      sy = f0 * y / z;
      J_s_p << f0 / z, T(0), -f0 * x / (z * z), T(0), f0 / z, -f0 * y / (z * z);
    } else {
      const T n = sqrt(n2);
      const double psi = internal::ScalarPart(atan2(n, z));
      if (!(psi <= double(psi_table_.back()))) return false;
      // Start from the table, then Newton on F(rho) = z rho + n pol(rho) in T, so derivatives
      // (ceres::Jet) come out of the last, converged steps.
      T rho(InitialRho(psi));
      T dF(0);
      bool converged = false;
      for (int it = 0; it < 30; ++it) {
        T pol_v, pol_d;
        EvalPol(rho, &pol_v, &pol_d);
        const T F = z * rho + n * pol_v;
        dF = z + n * pol_d;
        const T step = F / dF;
        rho -= step;
        const double s = std::abs(internal::ScalarPart(step));
        if (s <= double(NewtonTolerance<Scalar>()) * (1.0 + std::abs(internal::ScalarPart(rho)))) {
          converged = it > 0;  // at least one full step so derivatives flow
          if (converged) break;
        }
      }
      if (!converged || !(rho >= T(0)) || !(rho <= T(rho_limit_ * (1 + 1e-9)))) return false;
      const T g = rho / n;
      sx = x * g;
      sy = y * g;
      if (d_uv_d_p) {
        T pol_v, pol_d;
        EvalPol(rho, &pol_v, &pol_d);
        dF = z + n * pol_d;
        const T drho_dn = -pol_v / dF;
        const T drho_dz = -rho / dF;
        const T a = (drho_dn - g) / n2;  // dg/dx = a x, dg/dy = a y
        const Vec3<T> dg(a * x, a * y, drho_dz / n);
        J_s_p.row(0) = x * dg.transpose();
        J_s_p.row(1) = y * dg.transpose();
        J_s_p(0, 0) += g;
        J_s_p(1, 1) += g;
      }
    }
    (*uv) << sx + e * sy + cx, d * sx + c * sy + cy;
    if (d_uv_d_p) {
      Mat2<T> A;
      A << T(1), e, d, c;
      *d_uv_d_p = A * J_s_p;
    }
    return true;
  }

  bool Unproject(const Vec2<Scalar>& uv, Vec3<Scalar>* bearing) const {
    const Vec2<Scalar> s = SensorFromPixel(params_, uv);
    const Scalar rho = s.norm();
    if (!std::isfinite(rho) || !(rho <= rho_limit_)) return false;
    Scalar pol_v, pol_d;
    EvalPol(rho, &pol_v, &pol_d);
    const Vec3<Scalar> b(s[0], s[1], -pol_v);
    const Scalar n = b.norm();
    if (!(n > Scalar(0))) return false;
    *bearing = b / n;
    return true;
  }

  std::string Validate() const {
    const Params& p = params_;
    if (p.pol.empty()) return "the polynomial `pol` must have at least one coefficient";
    if (!AllFinite(p.pol.data(), int(p.pol.size())) ||
        !AllFinite(p.invpol.data(), int(p.invpol.size())))
      return "polynomial coefficients must be finite";
    if (!(std::isfinite(p.cx) && std::isfinite(p.cy) && std::isfinite(p.c) && std::isfinite(p.d) &&
          std::isfinite(p.e)))
      return "centre and affine parameters must be finite";
    if (!(p.pol[0] < Scalar(0))) return "pol[0] must be negative (OCamCalib convention)";
    if (!(std::abs(p.c - p.d * p.e) > Scalar(1e-9))) return "affine part c - d e must not be zero";
    if (!(rho_limit_ > Scalar(0))) return "the model's valid sensor radius is empty";
    return "";
  }

 private:
  static Vec2<Scalar> SensorFromPixel(const Params& p, const Vec2<Scalar>& uv) {
    const Scalar du = uv[0] - p.cx, dv = uv[1] - p.cy;
    const Scalar det = p.c - p.d * p.e;
    return Vec2<Scalar>((p.c * du - p.e * dv) / det, (dv - p.d * du) / det);
  }

  template <typename T>
  void EvalPol(const T& rho, T* value, T* deriv) const {
    T v(0), dv(0);
    for (int i = int(params_.pol.size()) - 1; i >= 0; --i) {
      dv = dv * rho + v;
      v = v * rho + T(params_.pol[i]);
    }
    *value = v;
    *deriv = dv;
  }

  Scalar RayAngle(Scalar rho) const {
    Scalar v, dv;
    EvalPol(rho, &v, &dv);
    return std::atan2(rho, -v);
  }

  void Update() {
    psi_table_.clear();
    rho_limit_ = 0;
    if (params_.pol.empty() || !(params_.pol[0] < Scalar(0))) return;
    const Scalar r_end =
        params_.rho_max > Scalar(0) ? params_.rho_max : Scalar(-1e3) * params_.pol[0];
    const int n = kTableSize - 1;
    Scalar prev_psi = RayAngle(Scalar(0));
    psi_table_.push_back(prev_psi);
    for (int i = 1; i <= n; ++i) {
      const Scalar rho = r_end * Scalar(i) / Scalar(n);
      const Scalar psi = RayAngle(rho);
      if (!(psi > prev_psi) || !(psi < Scalar(kPi))) break;  // folds back: domain ends here
      psi_table_.push_back(psi);
      prev_psi = psi;
    }
    rho_step_ = r_end / Scalar(n);
    rho_limit_ = rho_step_ * Scalar(psi_table_.size() - 1);
  }

  double InitialRho(double psi) const {
    const auto it = std::upper_bound(psi_table_.begin(), psi_table_.end(), Scalar(psi));
    if (it == psi_table_.begin()) return 0.0;
    if (it == psi_table_.end()) return double(rho_limit_);
    const std::size_t i = std::size_t(it - psi_table_.begin());
    const double p0 = double(psi_table_[i - 1]), p1 = double(psi_table_[i]);
    const double t = (psi - p0) / (p1 - p0);
    return (double(i - 1) + t) * double(rho_step_);
  }

  static constexpr int kTableSize = 1025;
  Params params_;
  std::vector<Scalar> psi_table_;  // ray angle off axis at rho = i * rho_step_
  Scalar rho_step_ = 0;
  Scalar rho_limit_ = 0;
};

using Scaramuzza = ScaramuzzaT<double>;

}  // namespace optikin::camera

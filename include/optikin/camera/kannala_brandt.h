// Kannala-Brandt fisheye model: the model of cv::fisheye and of Kalibr's `pinhole-equi`.
//
//   theta = atan2(r, z),  r = sqrt(x^2 + y^2)
//   d(theta) = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
//   u = fx d x / r + cx,  v = fy d y / r + cy
//
// theta is computed with atan2, not atan(r / z) as cv::fisheye does, so rays more than 90 degrees
// off the optical axis (z < 0) project to the correct side of the image. The valid domain is
// 0 <= theta <= max_theta(), where max_theta() is the first angle at which d(theta) stops
// increasing (or pi). Parameters: fx, fy, cx, cy [px], k1..k4 [dimensionless].
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "optikin/camera/model_common.h"

namespace optikin::camera {

template <typename Scalar_ = double>
class KannalaBrandtT {
 public:
  using Scalar = Scalar_;
  static constexpr int kNumParams = 8;
  static constexpr const char* kName = "kannala_brandt";
  static constexpr std::array<const char*, kNumParams> kParamNames = {"fx", "fy", "cx", "cy",
                                                                      "k1", "k2", "k3", "k4"};
  using Params = Eigen::Matrix<Scalar, kNumParams, 1>;

  KannalaBrandtT() {
    params_ << 1, 1, 0, 0, 0, 0, 0, 0;
    Update();
  }
  explicit KannalaBrandtT(const Params& params) : params_(params) { Update(); }

  const Params& params() const { return params_; }
  // Largest angle off the optical axis in the model's domain [rad].
  Scalar max_theta() const { return max_theta_; }

  // Projects a point (or bearing) in the camera frame to a pixel. Returns false outside the
  // domain (the origin, or more than max_theta() off axis); `uv` is then left untouched.
  template <typename T>
  bool Project(const Vec3<T>& p_in_cam, Vec2<T>* uv, Mat23<T>* d_uv_d_p = nullptr) const {
    using std::atan2;
    using std::sqrt;
    const T& x = p_in_cam[0];
    const T& y = p_in_cam[1];
    const T& z = p_in_cam[2];
    const T fx(params_[0]), fy(params_[1]), cx(params_[2]), cy(params_[3]);
    const T k1(params_[4]), k2(params_[5]), k3(params_[6]), k4(params_[7]);
    const T r2 = x * x + y * y;
    const T n2 = r2 + z * z;
    if (!(n2 > T(0))) return false;
    // Close to the axis theta ~ r / z and d / r -> 1 / z: use the pinhole limit, which keeps the
    // derivatives finite (sqrt(r2) has none at r = 0).
    if (r2 < T(1e-16) * z * z) {
      if (!(z > T(0))) return false;
      const T iz = T(1) / z;
      (*uv) << fx * x * iz + cx, fy * y * iz + cy;
      if (d_uv_d_p) {
        *d_uv_d_p << fx * iz, T(0), -fx * x * iz * iz, T(0), fy * iz, -fy * y * iz * iz;
      }
      return true;
    }
    const T r = sqrt(r2);
    const T theta = atan2(r, z);
    if (!(theta <= T(max_theta_))) return false;
    const T t2 = theta * theta;
    const T poly = T(1) + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)));
    const T d = theta * poly;
    const T d_over_r = d / r;
    (*uv) << fx * d_over_r * x + cx, fy * d_over_r * y + cy;
    if (d_uv_d_p) {
      const T dd_dtheta =
          T(1) + t2 * (T(3) * k1 + t2 * (T(5) * k2 + t2 * (T(7) * k3 + t2 * T(9) * k4)));
      // dtheta/dx = z x / (r n2), dtheta/dy = z y / (r n2), dtheta/dz = -r / n2
      const T a = dd_dtheta * z / (r2 * n2);  // (dd/dtheta) (dtheta/dx) / (r x)
      const T b = d / (r2 * r);
      const T dz = -dd_dtheta / n2;
      *d_uv_d_p << fx * (a * x * x + b * y * y), fx * (a - b) * x * y, fx * dz * x,
          fy * (a - b) * x * y, fy * (a * y * y + b * x * x), fy * dz * y;
    }
    return true;
  }

  // Unprojects a pixel to a unit bearing in the camera frame. Returns false for pixels outside
  // the valid image region (beyond d(max_theta)); `bearing` is then left untouched.
  bool Unproject(const Vec2<Scalar>& uv, Vec3<Scalar>* bearing) const {
    const Scalar mx = (uv[0] - params_[2]) / params_[0];
    const Scalar my = (uv[1] - params_[3]) / params_[1];
    const Scalar rho = std::sqrt(mx * mx + my * my);
    if (!std::isfinite(rho)) return false;
    if (rho > max_rho_) return false;
    if (rho < Scalar(1e-12)) {
      *bearing = Vec3<Scalar>(mx, my, Scalar(1)).normalized();
      return true;
    }
    Scalar theta;
    if (!SolveTheta(rho, &theta)) return false;
    const Scalar s = std::sin(theta) / rho;
    *bearing << s * mx, s * my, std::cos(theta);
    return true;
  }

  std::string Validate() const {
    std::string e = CheckPinholePart(params_[0], params_[1], params_[2], params_[3]);
    if (!e.empty()) return e;
    if (!AllFinite(params_.data() + 4, 4)) return "distortion coefficients k1..k4 must be finite";
    if (!(max_theta_ > Scalar(0.1))) return "distortion folds back within 0.1 rad of the axis";
    return "";
  }

 private:
  Scalar D(Scalar t) const {
    const Scalar t2 = t * t;
    return t * (Scalar(1) +
                t2 * (params_[4] + t2 * (params_[5] + t2 * (params_[6] + t2 * params_[7]))));
  }
  Scalar DPrime(Scalar t) const {
    const Scalar t2 = t * t;
    return Scalar(1) + t2 * (Scalar(3) * params_[4] +
                             t2 * (Scalar(5) * params_[5] +
                                   t2 * (Scalar(7) * params_[6] + t2 * Scalar(9) * params_[7])));
  }

  void Update() {
    const Scalar pi = Scalar(kPi);
    max_theta_ = pi;
    const int n = 2000;
    Scalar prev = 0;
    for (int i = 1; i <= n; ++i) {
      const Scalar t = pi * Scalar(i) / Scalar(n);
      if (!(DPrime(t) > Scalar(0))) {
        Scalar lo = prev, hi = t;
        for (int b = 0; b < 60; ++b) {
          const Scalar mid = Scalar(0.5) * (lo + hi);
          (DPrime(mid) > Scalar(0) ? lo : hi) = mid;
        }
        max_theta_ = lo;
        break;
      }
      prev = t;
    }
    max_rho_ = D(max_theta_);
    BuildTable();
  }

  // theta(rho) from the table, then Newton's method on d(theta) = rho. The table is fine enough
  // that two steps reach full precision; a third confirms. Bisection takes over in the rare case
  // Newton stalls (close to max_theta, where d' -> 0).
  bool SolveTheta(Scalar rho, Scalar* theta) const {
    const Scalar x = rho * rho_to_index_;
    const int i = std::min(int(x), kTableSize - 2);
    const Scalar f = x - Scalar(i);
    Scalar t = theta_table_[i] + f * (theta_table_[i + 1] - theta_table_[i]);
    const Scalar tol = NewtonTolerance<Scalar>() * (Scalar(1) + t);
    for (int it = 0; it < 6; ++it) {
      const Scalar step = (D(t) - rho) / DPrime(t);
      t = std::min(std::max(t - step, Scalar(0)), max_theta_);
      if (std::abs(step) <= tol) {
        *theta = t;
        return std::isfinite(t);
      }
    }
    return Bisect(rho, theta);
  }

  bool Bisect(Scalar rho, Scalar* theta) const {
    Scalar lo = 0, hi = max_theta_;
    for (int it = 0; it < 200 && hi - lo > NewtonTolerance<Scalar>() * (Scalar(1) + hi); ++it) {
      const Scalar mid = Scalar(0.5) * (lo + hi);
      (D(mid) > rho ? hi : lo) = mid;
    }
    *theta = Scalar(0.5) * (lo + hi);
    return std::isfinite(*theta);
  }

  void BuildTable() {
    rho_to_index_ = Scalar(kTableSize - 1) / max_rho_;
    theta_table_[0] = 0;
    for (int i = 1; i < kTableSize; ++i) {
      const Scalar rho = max_rho_ * Scalar(i) / Scalar(kTableSize - 1);
      Bisect(rho, &theta_table_[i]);
    }
  }

  static constexpr int kTableSize = 129;
  std::array<Scalar, kTableSize> theta_table_{};  // theta at rho = i / rho_to_index_
  Scalar rho_to_index_ = 0;
  Params params_;
  Scalar max_theta_ = Scalar(kPi);
  Scalar max_rho_ = Scalar(kPi);
};

using KannalaBrandt = KannalaBrandtT<double>;

}  // namespace optikin::camera

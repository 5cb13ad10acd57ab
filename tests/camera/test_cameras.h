// Realistic instances of every camera model, shared by the camera tests, in float and double.
#pragma once

#include "optikin/camera/camera.h"

namespace optikin::testing {

template <typename M>
struct TestCamera;

template <typename S>
struct TestCamera<camera::KannalaBrandtT<S>> {
  static camera::KannalaBrandtT<S> Make() {
    typename camera::KannalaBrandtT<S>::Params p;
    p << S(300.5), S(300.25), S(641.2), S(510.8), S(0.021), S(-0.0048), S(0.0011), S(-0.00021);
    return camera::KannalaBrandtT<S>(p);
  }
  static constexpr int kWidth = 1280, kHeight = 1024;
};

template <typename S>
struct TestCamera<camera::DoubleSphereT<S>> {
  static camera::DoubleSphereT<S> Make() {
    typename camera::DoubleSphereT<S>::Params p;
    p << S(348.2), S(347.9), S(639.7), S(511.4), S(-0.2), S(0.58);
    return camera::DoubleSphereT<S>(p);
  }
  static constexpr int kWidth = 1280, kHeight = 1024;
};

template <typename S>
struct TestCamera<camera::UnifiedT<S>> {
  static camera::UnifiedT<S> Make() {
    typename camera::UnifiedT<S>::Params p;
    p << S(710.2), S(709.8), S(638.5), S(512.2), S(1.65), S(-0.12), S(0.023), S(0.0004), S(-0.0003);
    return camera::UnifiedT<S>(p);
  }
  static constexpr int kWidth = 1280, kHeight = 1024;
};

template <typename S>
struct TestCamera<camera::ExtendedUnifiedT<S>> {
  static camera::ExtendedUnifiedT<S> Make() {
    typename camera::ExtendedUnifiedT<S>::Params p;
    p << S(391.0), S(390.6), S(640.2), S(512.9), S(0.63), S(1.07);
    return camera::ExtendedUnifiedT<S>(p);
  }
  static constexpr int kWidth = 1280, kHeight = 1024;
};

template <typename S>
struct TestCamera<camera::ScaramuzzaT<S>> {
  // The model of data/cameras/ocamcalib_calib_results.txt (a fisheye seeing ~114 deg off axis).
  static camera::ScaramuzzaT<S> Make() {
    typename camera::ScaramuzzaT<S>::Params p;
    p.pol = {S(-3.000000e+02), S(0), S(1.291952e-03), S(-1.186154e-06), S(2.792199e-09)};
    p.cx = S(640.75);
    p.cy = S(512.25);
    p.c = S(1.0002);
    p.d = S(0.0003);
    p.e = S(-0.00015);
    p.rho_max = camera::ScaramuzzaT<S>::CornerRadius(p, kWidth, kHeight);
    return camera::ScaramuzzaT<S>(p);
  }
  static constexpr int kWidth = 1280, kHeight = 1024;
};

template <typename S>
struct TestCamera<camera::PinholeRadTanT<S>> {
  static camera::PinholeRadTanT<S> Make() {
    typename camera::PinholeRadTanT<S>::Params p;
    p << S(461.6), S(460.3), S(362.7), S(246.0), S(-0.294719), S(0.08601), S(-0.0003341),
        S(-0.00054), S(-0.0105);
    return camera::PinholeRadTanT<S>(p);
  }
  static constexpr int kWidth = 752, kHeight = 480;
};

template <typename M>
camera::Camera MakeTestCamera() {
  return camera::Camera(TestCamera<M>::Make(), TestCamera<M>::kWidth, TestCamera<M>::kHeight);
}

}  // namespace optikin::testing

// The small layer every measurement kind stands on: where a link is in the camera frame, the
// fisheye's native resolution at a bearing, a pixel as a bearing with covariance, a tag's model
// corners, and 8-bit codes as linear intensity through the camera's response. No OpenCV here.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "optikin/camera/camera.h"
#include "optikin/camera/sphere.h"
#include "optikin/kinematics/rover_model.h"

namespace optikin::measure {

// The link's frame in the camera frame, from the mount-frame poses of forward kinematics.
inline kinematics::Rigid3d CamFromLink(const kinematics::RoverModel& rover,
                                       const std::vector<kinematics::Rigid3d>& poses, int link) {
  return rover.cam_from_mount * poses[std::size_t(link)];
}

// Native resolution at a bearing: fisheye pixels per radian (geometric mean of the axes).
inline double PixelsPerRadian(const camera::Camera& cam, const Vec3d& b) {
  Mat2d M;
  if (!camera::TangentFromPixelJacobian(cam, b, camera::TangentBasis(b), &M)) return 0;
  const double det = std::abs(M.determinant());
  return det > 0 ? 1.0 / std::sqrt(det) : 0;
}

// A bearing with its tangent covariance from an isotropic pixel noise in the fisheye image.
inline bool FromPixel(const camera::Camera& cam, const Vec2d& uv, double sigma_px,
                      camera::BearingMeasurement* out) {
  return camera::PixelToBearing(cam, uv, sigma_px * sigma_px * Mat2d::Identity(), out);
}

// Tag corners in the tag frame, in libapriltag's order for an upright tag (bottom-left,
// bottom-right, top-right, top-left of the printed tag; x right, y up, z towards the viewer).
inline std::array<Vec3d, 4> TagCorners(double size) {
  const double h = 0.5 * size;
  return {Vec3d(-h, -h, 0), Vec3d(h, -h, 0), Vec3d(h, h, 0), Vec3d(-h, h, 0)};
}

// Linear intensity [0, 1] of an 8-bit code value through the camera's response (gamma 2.2 when
// its file says none), and the same as 8 bits.
struct Linearizer {
  std::array<float, 256> lut{};
  std::array<std::uint8_t, 256> lut8{};
  explicit Linearizer(const camera::Response& response = {}) {
    for (int i = 0; i < 256; ++i) {
      lut[std::size_t(i)] = float(response.ToLinear(i / 255.0));
      lut8[std::size_t(i)] = std::uint8_t(std::lround(255.0 * lut[std::size_t(i)]));
    }
  }
};

}  // namespace optikin::measure

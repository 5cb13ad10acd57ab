// A local rectified view on the sphere: a small virtual pinhole camera looking along one bearing,
// at the fisheye's native resolution there, whose pixels are resampled from the fisheye image
// through a grid map (grid_map.h). Tags are fitted and detected in such views: their edges are
// straight there, which the fisheye bends.
#pragma once

#include <algorithm>

#include "common.h"

namespace optikin::measure {

// Pixel (x, y) with centre c and focal f is the ray R [(x - c) / f, (y - c) / f, 1] in the
// camera frame.
struct VirtualView {
  Mat3d R = Mat3d::Identity();  // cam_from_view
  double f = 1, c = 0;
  int n = 0;  // n x n pixels
  Vec3d Ray(double x, double y) const {
    return (R * Vec3d((x - c) / f, (y - c) / f, 1)).normalized();
  }
  // Where a point in the camera frame lands in the view's pixels (in front of it: p.z() > 0).
  Vec2d Pixel(const Vec3d& p_in_cam) const {
    const Vec3d p = R.transpose() * p_in_cam;
    return Vec2d(f * p.x() / p.z() + c, f * p.y() / p.z() + c);
  }
};

// A view looking at `centre` (camera frame), its x axis as near the camera's as it can be, its
// focal length the fisheye's native resolution along that bearing (size and centre still unset).
inline VirtualView ViewTowards(const camera::Camera& cam, const Vec3d& centre) {
  VirtualView v;
  const Vec3d z = centre.normalized();
  Vec3d x = Vec3d::UnitX() - z.x() * z;
  if (x.norm() < 1e-6) x = Vec3d::UnitY() - z.y() * z;
  x.normalize();
  v.R << x, z.cross(x), z;
  v.f = std::max(1.0, PixelsPerRadian(cam, z));
  return v;
}

}  // namespace optikin::measure

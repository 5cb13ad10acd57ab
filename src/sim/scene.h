// The rover as the renderer draws it: one primitive per box, cylinder, sphere, tag, colour
// marker and wheel of the rover file, fixed on its link (scene building), and how a ray meets each
// in the primitive's own frame (ray casting). Tags are drawn from libapriltag's own tag36h11 bit
// patterns; wheels are textured cylinders with grousers and their correction markers.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "optikin/kinematics/rover_model.h"
#include "texture.h"

namespace optikin::sim {

using kinematics::Rigid3d;

constexpr double kEps = 1e-7;
constexpr double kInf = std::numeric_limits<double>::infinity();

enum class Kind : std::uint8_t { kBox, kWheel, kTag, kDisc, kCylinder, kSphere };

// A drawable primitive, fixed on a link.
struct Prim {
  Kind kind = Kind::kBox;
  int link = 0;
  Rigid3d link_from_prim;
  Vec3d half = Vec3d::Zero();  // box: half sizes; wheel: (half width, radius); tag: (half extent,
                               // cell); cylinder: (radius, half length); sphere: (radius)
  Vec3d albedo = Vec3d::Constant(0.5);
  int tag = -1;             // index into tag bit images
  int wheel = -1;           // index into the rover's wheel links
  double bound_radius = 0;  // bounding sphere radius about the prim origin
  // Tighter bounds for culling per tile: spheres (centre in the prim's frame, radius) that cover
  // it. A long beam's one bounding sphere can contain the camera and so cover every tile.
  std::vector<std::pair<Vec3d, double>> cull;
};

// A primitive placed for one frame.
struct Placed {
  Rigid3d mount_from_prim, prim_from_mount;
  Vec3d camera_in_prim;  // the camera centre in the primitive's frame
  Vec3d centre;          // bounding sphere centre in mount
  double radius = 0;
};

struct Hit {
  double t = kInf;
  Vec3d n = Vec3d::UnitZ();  // normal in mount
  Vec3d albedo = Vec3d::Zero();
  std::uint32_t key = 0;  // primitive and feature, for edge detection
  int prim = -1;
};

struct SceneWheel {
  kinematics::WheelCylinder cyl;
  std::vector<kinematics::CorrectionMarker> markers;
};

// The rover's primitives, the tags' bit images, the wheels' treads.
struct Scene {
  std::vector<Prim> prims;
  // Each tag's printed cells (measure/tag_cells.h): row-major, 1 = white, width x width.
  struct TagCells {
    int width = 0;
    std::vector<std::uint8_t> cells;
  };
  std::vector<TagCells> tag_bits;
  std::vector<SceneWheel> wheels;
  Texture tread;  // the wheels' tread texture

  // From a rover file; the tread texture from `seed`. Throws std::invalid_argument for a tag of
  // a family libapriltag does not have, or an id its family does not have.
  static Scene Build(const kinematics::RoverModel& rover, std::uint64_t seed);

  // `o` is the ray origin already in the primitive's frame (the camera centre's is computed once
  // per frame), `d_m` the direction in the mount frame.
  // `shade`: also the normal, albedo and key of the hit (only the nearest surface needs them).
  template <bool shade>
  bool IntersectLocal(const Prim& p, const Placed& pl, std::size_t index, const Vec3d& o,
                      const Vec3d& d_m, double tmax, Hit* hit) const;
  // The same from a ray origin in the mount frame.
  template <bool shade>
  bool Intersect(const Prim& p, const Placed& pl, std::size_t index, const Vec3d& o_m,
                 const Vec3d& d_m, double tmax, Hit* hit) const {
    return IntersectLocal<shade>(p, pl, index, pl.prim_from_mount * o_m, d_m, tmax, hit);
  }

 private:
  // A wheel's normal, albedo and key at the hit point q (its frame): part 0 tread, 1 cap.
  void ShadeWheel(const Prim& p, const Placed& pl, std::size_t index, const Vec3d& q, int part,
                  Hit* hit) const;
};

template <bool shade>
inline bool Scene::IntersectLocal(const Prim& p, const Placed& pl, std::size_t index,
                                  const Vec3d& o, const Vec3d& d_m, double tmax, Hit* hit) const {
  const Vec3d d = pl.prim_from_mount.R * d_m;
  switch (p.kind) {
    case Kind::kBox: {
      double t0 = -kInf, t1 = kInf;
      int axis = 0;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-15) {
          if (std::abs(o[a]) > p.half[a]) return false;
          continue;
        }
        const double inv = 1.0 / d[a];
        double ta = (-p.half[a] - o[a]) * inv, tb = (p.half[a] - o[a]) * inv;
        if (ta > tb) std::swap(ta, tb);
        if (ta > t0) {
          t0 = ta;
          axis = a;
        }
        t1 = std::min(t1, tb);
      }
      if (!(t0 <= t1) || !(t0 > kEps) || !(t0 < tmax)) return false;
      hit->t = t0;
      if constexpr (shade) {
        Vec3d n = Vec3d::Zero();
        n[axis] = d[axis] > 0 ? -1 : 1;
        hit->n = pl.mount_from_prim.R * n;
        hit->albedo = p.albedo;
        hit->key = std::uint32_t(index + 1) << 8;
      }
      return true;
    }
    case Kind::kDisc:
    case Kind::kTag: {
      if (!(d[2] < 0) || !(o[2] > 0)) return false;  // front face only
      const double t = -o[2] / d[2];
      if (!(t > kEps) || !(t < tmax)) return false;
      const double x = o[0] + t * d[0], y = o[1] + t * d[1];
      std::uint32_t feature = 0;
      if (p.kind == Kind::kDisc) {
        if (x * x + y * y > p.half[0] * p.half[0]) return false;
        if constexpr (shade) hit->albedo = p.albedo;
      } else {
        if (std::abs(x) >= p.half[0] || std::abs(y) >= p.half[0]) return false;
        if constexpr (shade) {
          const TagCells& tc = tag_bits[std::size_t(p.tag)];
          const std::int64_t w = tc.width;
          const double h = 0.5 * double(w);
          const int col = int(std::min<std::int64_t>(
              w - 1, std::max<std::int64_t>(0, FloorInt(x / p.half[1] + h))));
          const int row = int(std::min<std::int64_t>(
              w - 1, std::max<std::int64_t>(0, FloorInt(h - y / p.half[1]))));
          const bool white = tc.cells[std::size_t(row * w + col)] != 0;
          hit->albedo = white ? Vec3d::Constant(0.88) : Vec3d::Constant(0.04);
          feature = white ? 1 : 0;
        }
      }
      hit->t = t;
      if constexpr (shade) {
        hit->n = pl.mount_from_prim.R.col(2);
        hit->key = (std::uint32_t(index + 1) << 8) | feature;
      }
      return true;
    }
    case Kind::kCylinder: {  // about z, capped
      const double r = p.half[0], hl = p.half[1];
      double best = tmax;
      int face = -1;  // 0 side, 1 cap
      const double a = d[0] * d[0] + d[1] * d[1];
      if (a > 1e-18) {
        const double b = o[0] * d[0] + o[1] * d[1];
        const double c = o[0] * o[0] + o[1] * o[1] - r * r;
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double t = (-b - std::sqrt(disc)) / a;  // the near side (the far one is behind)
          if (t > kEps && t < best && std::abs(o[2] + t * d[2]) <= hl) {
            best = t;
            face = 0;
          }
        }
      }
      if (std::abs(d[2]) > 1e-15) {
        const double t = ((o[2] > 0 ? hl : -hl) - o[2]) / d[2];
        const double x = o[0] + t * d[0], y = o[1] + t * d[1];
        if (t > kEps && t < best && x * x + y * y <= r * r) {
          best = t;
          face = 1;
        }
      }
      if (face < 0) return false;
      hit->t = best;
      if constexpr (shade) {
        const Vec3d q = o + best * d;
        const Vec3d n =
            face == 0 ? Vec3d(q[0], q[1], 0).normalized() : Vec3d(0, 0, q[2] > 0 ? 1.0 : -1.0);
        hit->n = pl.mount_from_prim.R * n;
        hit->albedo = p.albedo;
        hit->key = (std::uint32_t(index + 1) << 8) | std::uint32_t(face);
      }
      return true;
    }
    case Kind::kSphere: {
      const double r = p.half[0];
      const double b = o.dot(d), c = o.squaredNorm() - r * r, disc = b * b - c;
      if (!(disc >= 0)) return false;
      const double t = -b - std::sqrt(disc);
      if (!(t > kEps) || !(t < tmax)) return false;
      hit->t = t;
      if constexpr (shade) {
        hit->n = pl.mount_from_prim.R * (o + t * d).normalized();
        hit->albedo = p.albedo;
        hit->key = std::uint32_t(index + 1) << 8;
      }
      return true;
    }
    case Kind::kWheel: {
      const double hw = p.half[0], r = p.half[1];
      double best = tmax;
      int part = -1;  // 0 tread, 1 cap
      const double a = d[1] * d[1] + d[2] * d[2];
      if (a > 1e-18) {
        const double b = o[1] * d[1] + o[2] * d[2];
        const double c = o[1] * o[1] + o[2] * o[2] - r * r;
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double sq = std::sqrt(disc), inv_a = 1.0 / a;
          for (double t : {(-b - sq) * inv_a, (-b + sq) * inv_a}) {
            if (t > kEps && t < best && std::abs(o[0] + t * d[0]) <= hw) {
              best = t;
              part = 0;
              break;
            }
          }
        }
      }
      if (std::abs(d[0]) > 1e-15) {
        const double inv = 1.0 / d[0];
        for (double side : {-hw, hw}) {
          const double t = (side - o[0]) * inv;
          if (!(t > kEps) || !(t < best)) continue;
          const double y = o[1] + t * d[1], z = o[2] + t * d[2];
          if (y * y + z * z <= r * r) {
            best = t;
            part = 1;
          }
        }
      }
      if (part < 0) return false;
      hit->t = best;
      if constexpr (shade) ShadeWheel(p, pl, index, o + best * d, part, hit);
      return true;
    }
  }
  return false;
}

}  // namespace optikin::sim

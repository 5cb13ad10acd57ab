#include "culling.h"

#include <cmath>

namespace optikin::sim {

void CameraRays::BuildRays(const kinematics::RoverModel& rover, const camera::Camera& camera,
                           double lens_fov_deg) {
  const Rigid3d mount_from_cam = rover.cam_from_mount.Inverse();
  origin = mount_from_cam.t;
  rays.assign(std::size_t(w) * h, Eigen::Vector3f::Zero());
  valid.assign(std::size_t(w) * h, 0);
  const double max_angle = 0.5 * lens_fov_deg * kPi / 180.0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      Vec3d b;
      if (!camera.Unproject(Vec2d(u, v), &b)) continue;
      if (std::atan2(std::hypot(b[0], b[1]), b[2]) > max_angle) continue;
      rays[std::size_t(v) * w + u] = (mount_from_cam.R * b).cast<float>();
      valid[std::size_t(v) * w + u] = 1;
    }
  }
  row_span.assign(std::size_t(h), {0, 0});
  for (int v = 0; v < h; ++v) {
    int first = w, last = -1;
    for (int u = 0; u < w; ++u) {
      if (!valid[std::size_t(v) * w + u]) continue;
      first = std::min(first, u);
      last = u;
    }
    if (last >= first) row_span[std::size_t(v)] = {first, last + 1};
  }
}

void CameraRays::BuildGroundLevels(double ground_z, int max_level) {
  ground_level.assign(std::size_t(w) * h, 0);
  auto ground = [&](std::size_t i, Vec3d* g) {
    const Vec3d d = Ray(i);
    if (!valid[i] || !(d[2] < -1e-9)) return false;
    *g = origin + ((ground_z - origin[2]) / d[2]) * d;
    return true;
  };
  for (int v = 0; v + 1 < h; ++v) {
    for (int u = 0; u + 1 < w; ++u) {
      const std::size_t i = std::size_t(v) * w + u;
      Vec3d g, gu, gv;
      if (!ground(i, &g) || !ground(i + 1, &gu) || !ground(i + std::size_t(w), &gv)) continue;
      const double footprint = std::max((gu - g).norm(), (gv - g).norm()) / kGroundTexel;
      int level = 0;
      while (level < max_level && footprint > double(2 << level)) ++level;
      ground_level[i] = std::uint8_t(level);
    }
  }
}

void CameraRays::BuildTiles(double ground_z) {
  tiles_x = (w + kTile - 1) / kTile;
  tiles_y = (h + kTile - 1) / kTile;
  const std::size_t n = std::size_t(tiles_x) * tiles_y;
  tile_dir.assign(n, Vec3d::UnitZ());
  tile_cos.assign(n, 1.0);
  tile_half.assign(n, 0.0);
  tile_sin.assign(n, 0.0);
  tile_ground.assign(n, Eigen::Vector4d(kInf, kInf, -kInf, -kInf));
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      const std::size_t t = std::size_t(ty) * tiles_x + tx;
      Vec3d sum = Vec3d::Zero();
      bool any = false;
      ForTilePixels(tx, ty, [&](int u, int v) {
        const std::size_t i = std::size_t(v) * w + u;
        if (!valid[i]) return;
        sum += Ray(i);
        any = true;
      });
      if (!any) continue;
      tile_dir[t] = sum.normalized();
      double worst = 1.0;
      ForTilePixels(tx, ty, [&](int u, int v) {
        const std::size_t i = std::size_t(v) * w + u;
        if (!valid[i]) return;
        const Vec3d d = Ray(i);
        worst = std::min(worst, tile_dir[t].dot(d));
        if (d[2] < -1e-6) {  // ground hit of this ray
          const double s = (ground_z - origin[2]) / d[2];
          const Vec3d g = origin + s * d;
          Eigen::Vector4d& b = tile_ground[t];
          b[0] = std::min(b[0], g[0]);
          b[1] = std::min(b[1], g[1]);
          b[2] = std::max(b[2], g[0]);
          b[3] = std::max(b[3], g[1]);
        }
      });
      // Margin: a pixel's supersamples reach half a pixel beyond its centre ray.
      tile_half[t] = std::acos(std::min(1.0, worst)) + 0.01;
      tile_cos[t] = std::cos(tile_half[t]);
      tile_sin[t] = std::sin(tile_half[t]);
    }
  }
  supers_x = (tiles_x + kSuper - 1) / kSuper;
  supers_y = (tiles_y + kSuper - 1) / kSuper;
  const std::size_t ns = std::size_t(supers_x) * supers_y;
  super_dir.assign(ns, Vec3d::UnitZ());
  super_half.assign(ns, 0.0);
  super_cos.assign(ns, 1.0);
  super_sin.assign(ns, 0.0);
  super_ground.assign(ns, Eigen::Vector4d(kInf, kInf, -kInf, -kInf));
  for (int sy = 0; sy < supers_y; ++sy) {
    for (int sx = 0; sx < supers_x; ++sx) {
      const std::size_t st = std::size_t(sy) * supers_x + sx;
      Vec3d sum = Vec3d::Zero();
      ForSuperTiles(sx, sy, [&](std::size_t t) {
        if (tile_half[t] > 0) sum += tile_dir[t];
      });
      if (sum.squaredNorm() == 0) continue;
      super_dir[st] = sum.normalized();
      double half = 0;
      Eigen::Vector4d& b = super_ground[st];
      ForSuperTiles(sx, sy, [&](std::size_t t) {
        if (tile_half[t] == 0) return;
        half = std::max(
            half, std::acos(std::min(1.0, super_dir[st].dot(tile_dir[t]))) + tile_half[t] + 1e-9);
        const Eigen::Vector4d& g = tile_ground[t];
        b = Eigen::Vector4d(std::min(b[0], g[0]), std::min(b[1], g[1]), std::max(b[2], g[2]),
                            std::max(b[3], g[3]));
      });
      super_half[st] = std::min(half, kPi);
      super_cos[st] = std::cos(super_half[st]);
      super_sin[st] = std::sin(super_half[st]);
    }
  }
}

void PlacePrims(const Scene& scene, const kinematics::RoverModel& rover, const Vec3d& origin,
                const double* state, Frame* f) {
  const std::vector<Prim>& prims = scene.prims;
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(rover, state, &poses);
  f->placed.resize(prims.size());
  f->centre_from_origin.resize(prims.size());
  for (std::size_t i = 0; i < prims.size(); ++i) {
    Placed& pl = f->placed[i];
    pl.mount_from_prim = poses[std::size_t(prims[i].link)] * prims[i].link_from_prim;
    pl.prim_from_mount = pl.mount_from_prim.Inverse();
    pl.centre = pl.mount_from_prim.t;
    pl.radius = prims[i].bound_radius + 1e-4;
    pl.camera_in_prim = pl.prim_from_mount * origin;
    f->centre_from_origin[i] = pl.centre - origin;
  }
}

bool Visible(const Scene& scene, const Vec3d& origin, const Frame& f, const Vec3d& p_in_mount) {
  const std::vector<Prim>& prims = scene.prims;
  const Vec3d rel = p_in_mount - origin;
  const double dist = rel.norm();
  if (!(dist > 0)) return false;
  const Vec3d d = rel / dist;
  for (std::size_t i = 0; i < prims.size(); ++i) {
    const Placed& pl = f.placed[i];
    Hit hit;
    if (scene.IntersectLocal<false>(prims[i], pl, i, pl.camera_in_prim, d, dist - 1e-4, &hit))
      return false;
  }
  return true;
}

void Place(const Scene& scene, const kinematics::RoverModel& rover, const CameraRays& cam,
           const RenderOptions& opt, const double* state, const GroundPose& ground, Frame* f) {
  const std::vector<Prim>& prims = scene.prims;
  const Vec3d& origin = cam.origin;
  PlacePrims(scene, rover, origin, state, f);
  f->ground = ground;
  f->cos_heading = std::cos(ground.heading);
  f->sin_heading = std::sin(ground.heading);
  // Which primitives can cast a shadow on which: a caster's cull sphere, swept towards the sun
  // from any point of a receiver's cull sphere.
  const Vec3d& sun_dir = opt.sun_in_mount;
  f->prim_shadow.assign(prims.size(), {});
  if (opt.shadows && sun_dir[2] > 0) {
    std::vector<std::vector<std::pair<Vec3d, double>>> spheres(prims.size());
    for (std::size_t i = 0; i < prims.size(); ++i)
      for (const auto& [c, r] : prims[i].cull)
        spheres[i].push_back({f->placed[i].mount_from_prim * c, r + 1e-4});
    for (std::size_t rec = 0; rec < prims.size(); ++rec) {
      for (std::size_t cas = 0; cas < prims.size(); ++cas) {
        if (cas == rec) continue;
        bool may = false;
        for (const auto& [cr, rr] : spheres[rec]) {
          for (const auto& [cc, rc] : spheres[cas]) {
            const Vec3d oc = cc - cr;
            const double tc = oc.dot(sun_dir), reach = rc + rr;
            if (tc >= -reach && oc.squaredNorm() - tc * tc <= reach * reach) {
              may = true;
              break;
            }
          }
          if (may) break;
        }
        if (may) f->prim_shadow[rec].push_back(int(cas));
      }
    }
  }
  const std::size_t nt = cam.tile_dir.size();
  f->tile_prims.assign(nt, {});
  f->tile_shadow.assign(nt, {});
  const Vec3d& sun = opt.sun_in_mount;
  for (std::size_t i = 0; i < prims.size(); ++i) {
    const Placed& pl = f->placed[i];
    for (const auto& [c_in_prim, r_cull] : prims[i].cull) {
      const Vec3d centre = pl.mount_from_prim * c_in_prim;
      const double radius = r_cull + 1e-4;
      const Vec3d rel = centre - origin;
      const double dist = rel.norm();
      const double ang = dist > radius ? std::asin(radius / dist) : kPi;
      const double cos_ang = std::cos(ang), sin_ang = std::sin(ang);
      const Vec3d dir = rel / dist;
      // Shadow footprint of the sphere on the ground (a bounding circle).
      const double drop = (centre[2] - opt.ground_z) / std::max(sun[2], 0.05);
      const Vec2d foot(centre[0] - sun[0] * drop, centre[1] - sun[1] * drop);
      const double foot_r = radius / std::max(sun[2], 0.05);
      // Whether a cone (axis, half-angle) meets the sphere's: angle(axis, dir) <= half + ang,
      // i.e. dot >= cos(half + ang) (always if half + ang >= pi).
      auto in_cone = [&](const Vec3d& axis, double half, double c, double s_half) {
        return half + ang >= kPi || axis.dot(dir) >= c * cos_ang - s_half * sin_ang;
      };
      auto in_foot = [&](const Eigen::Vector4d& b) {  // ground box meets the footprint
        if (b[0] > b[2]) return false;
        const double dx = std::max({b[0] - foot[0], 0.0, foot[0] - b[2]});
        const double dy = std::max({b[1] - foot[1], 0.0, foot[1] - b[3]});
        return dx * dx + dy * dy <= foot_r * foot_r;
      };
      const bool shadows = opt.shadows && sun[2] > 0;
      for (int sy = 0; sy < cam.supers_y; ++sy) {
        for (int sx = 0; sx < cam.supers_x; ++sx) {
          const std::size_t st = std::size_t(sy) * cam.supers_x + sx;
          if (cam.super_half[st] == 0.0) continue;  // no valid pixel
          const bool view =
              in_cone(cam.super_dir[st], cam.super_half[st], cam.super_cos[st], cam.super_sin[st]);
          const bool shade = shadows && in_foot(cam.super_ground[st]);
          if (!view && !shade) continue;
          cam.ForSuperTiles(sx, sy, [&](std::size_t t) {
            if (cam.tile_half[t] == 0.0) return;
            std::vector<int>& cand = f->tile_prims[t];
            if (view && (cand.empty() || cand.back() != int(i)) &&
                in_cone(cam.tile_dir[t], cam.tile_half[t], cam.tile_cos[t], cam.tile_sin[t]))
              cand.push_back(int(i));
            std::vector<int>& casters = f->tile_shadow[t];
            if (shade && (casters.empty() || casters.back() != int(i)) &&
                in_foot(cam.tile_ground[t]))
              casters.push_back(int(i));
          });
        }
      }
    }
  }
}

}  // namespace optikin::sim

#include "shading.h"

#include <algorithm>

namespace optikin::sim {

bool Shading::Occluded(const Frame& f, const Vec3d& p, const std::vector<int>& casters) const {
  const Vec3d& sun = opt_.sun_in_mount;
  for (int i : casters) {
    const Placed& pl = f.placed[std::size_t(i)];
    const Vec3d oc = pl.centre - p;
    const double tc = oc.dot(sun);
    if (tc < -pl.radius) continue;
    if (oc.squaredNorm() - tc * tc > pl.radius * pl.radius) continue;
    Hit hh;
    if (scene_.Intersect<false>(scene_.prims[std::size_t(i)], pl, std::size_t(i), p, sun, kInf,
                                &hh))
      return true;
  }
  return false;
}

Vec3d Shading::GroundRadiance(const Frame& f, const Vec3d& d, int level,
                              const std::vector<int>* casters, int* sunlit) const {
  const double t = (opt_.ground_z - rays_.origin[2]) / d[2];
  const double px = rays_.origin[0] + t * d[0], py = rays_.origin[1] + t * d[1];
  const double c = f.cos_heading, s = f.sin_heading;
  const double wx = f.ground.x + c * px - s * py;
  const double wy = f.ground.y + s * px + c * py;
  const double fine =
      ground_.fine.Sample(wx * (1.0 / kGroundTexel), wy * (1.0 / kGroundTexel), level);
  const double coarse = ground_.coarse.Sample(wx * 20.0, wy * 20.0);  // 5 cm texels
  const double a = 0.25 + 0.35 * fine + 0.2 * coarse;
  const Vec3d& sun = opt_.sun_in_mount;
  double lit = std::max(0.0, sun[2]);
  if (lit > 0 && opt_.shadows) {
    if (*sunlit < 0) {
      *sunlit =
          !casters->empty() && Occluded(f, Vec3d(px, py, opt_.ground_z + 1e-6), *casters) ? 0 : 1;
    }
    lit *= *sunlit;
  }
  return Vec3d(a * 1.05, a, a * 0.92) * (opt_.ambient + opt_.sun_intensity * lit);
}

Vec3d Shading::Trace(const Frame& f, std::size_t tile, const Vec3d& d, std::uint32_t* key,
                     int* sunlit, std::ptrdiff_t pixel) const {
  Hit best;
  for (int i : f.tile_prims[tile]) {
    // Bounding sphere first: most candidates of a tile miss most of its rays.
    const Vec3d& oc = f.centre_from_origin[std::size_t(i)];
    const double tc = oc.dot(d);
    const double r = f.placed[std::size_t(i)].radius;
    if (oc.squaredNorm() - tc * tc > r * r || tc + r < 0) continue;
    const Placed& pl = f.placed[std::size_t(i)];
    if (scene_.IntersectLocal<false>(scene_.prims[std::size_t(i)], pl, std::size_t(i),
                                     pl.camera_in_prim, d, best.t, &best))
      best.prim = i;
  }
  if (best.prim >= 0) {  // shade the nearest surface only
    const std::size_t i = std::size_t(best.prim);
    scene_.IntersectLocal<true>(scene_.prims[i], f.placed[i], i, f.placed[i].camera_in_prim, d,
                                kInf, &best);
  }
  const Vec3d& sun = opt_.sun_in_mount;
  if (best.prim >= 0) {
    *key = best.key;
    const Vec3d p = rays_.origin + best.t * d;
    double lit = std::max(0.0, best.n.dot(sun));
    if (lit > 0 && opt_.shadows) {
      if (*sunlit < 0)
        *sunlit = Occluded(f, p + 1e-6 * best.n, f.prim_shadow[std::size_t(best.prim)]) ? 0 : 1;
      lit *= *sunlit;
    }
    return best.albedo * (opt_.ambient + opt_.sun_intensity * lit);
  }
  if (d[2] < -1e-9) {
    *key = 0;
    return GroundRadiance(f, d, pixel >= 0 ? rays_.ground_level[std::size_t(pixel)] : 0,
                          &f.tile_shadow[tile], sunlit);
  }
  *key = 0;  // sky: like the ground, not an edge worth supersampling (the horizon)
  return Vec3d::Constant(kSky);
}

}  // namespace optikin::sim

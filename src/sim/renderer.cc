#include "optikin/sim/renderer.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace optikin::sim {

using kinematics::Rigid3d;

namespace {

constexpr double kEps = 1e-7;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kTile = 16;
constexpr int kSuper = 4;               // tiles per super-tile side
constexpr double kGroundTexel = 0.002;  // [m] the fine regolith texture's texel
constexpr double kSky = 0.01;           // radiance of the sky (beyond the horizon)

// floor() as an integer without a libm call (baseline x86-64 has no SSE4.1 roundsd). Valid for
// |x| < 2^62.
inline std::int64_t FloorInt(double x) {
  const std::int64_t i = std::int64_t(x);
  return i - std::int64_t(x < double(i));
}

std::uint64_t SplitMix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

double Hash01(std::int64_t x, std::int64_t y, std::uint64_t seed) {
  const std::uint64_t h = SplitMix(seed ^ SplitMix(std::uint64_t(x) * 0x632BE59BD9B4E019ull ^
                                                   std::uint64_t(y) * 0x8CB92BA72F3D8DD7ull));
  return double(h >> 11) * (1.0 / 9007199254740992.0);
}

// Tileable multi-octave value noise in [0, 1], n x n texels, sampled bilinearly with wrap-around.
struct Texture {
  int n = 0;
  std::vector<float> v;
  static Texture Noise(int n, std::uint64_t seed, int octaves, double persistence) {
    Texture t;
    t.n = n;
    t.v.assign(std::size_t(n) * n, 0.0f);
    double amp = 1.0, total = 0.0;
    for (int o = 0; o < octaves; ++o) {
      const int cells = std::max(2, n >> (octaves - 1 - o));  // coarse to fine, tileable
      const double scale = double(cells) / n;
      for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
          const double fx = x * scale, fy = y * scale;
          const int x0 = int(fx), y0 = int(fy);
          const double ax = fx - x0, ay = fy - y0;
          const double sx = ax * ax * (3 - 2 * ax), sy = ay * ay * (3 - 2 * ay);
          auto g = [&](int i, int j) { return Hash01(i % cells, j % cells, seed + 7919 * o); };
          const double a = g(x0, y0) + sx * (g(x0 + 1, y0) - g(x0, y0));
          const double b = g(x0, y0 + 1) + sx * (g(x0 + 1, y0 + 1) - g(x0, y0 + 1));
          t.v[std::size_t(y) * n + x] += float(amp * (a + sy * (b - a)));
        }
      }
      total += amp;
      amp *= persistence;
    }
    for (float& f : t.v) f = float(f / total);
    return t;
  }
  // Bilinear sample at texel coordinates, wrapping around (n is a power of two).
  float Sample(double x, double y) const {
    const std::int64_t ix = FloorInt(x), iy = FloorInt(y);
    const double fx = double(ix), fy = double(iy);
    const int mask = n - 1;
    const int x0 = int(ix & mask), y0 = int(iy & mask);
    const int x1 = (x0 + 1) & mask, y1 = (y0 + 1) & mask;
    const float ax = float(x - fx), ay = float(y - fy);
    const float* r0 = &v[std::size_t(y0) * std::size_t(n)];
    const float* r1 = &v[std::size_t(y1) * std::size_t(n)];
    const float a = r0[x0] + ax * (r0[x1] - r0[x0]);
    const float b = r1[x0] + ax * (r1[x1] - r1[x0]);
    return a + ay * (b - a);
  }
};

// A texture with its mip levels (each half the size, box-filtered), so a pixel that sees many
// texels of far ground samples their average: no aliasing, and far fewer cache misses.
struct MipTexture {
  std::vector<Texture> levels;
  explicit MipTexture(Texture base = {}) {
    if (base.n == 0) return;
    levels.push_back(std::move(base));
    while (levels.back().n > 8) {
      const Texture& up = levels.back();
      Texture down;
      down.n = up.n / 2;
      down.v.resize(std::size_t(down.n) * down.n);
      for (int y = 0; y < down.n; ++y)
        for (int x = 0; x < down.n; ++x) {
          const std::size_t a = std::size_t(2 * y) * up.n + 2 * x, b = a + std::size_t(up.n);
          down.v[std::size_t(y) * down.n + x] =
              0.25f * (up.v[a] + up.v[a + 1] + up.v[b] + up.v[b + 1]);
        }
      levels.push_back(std::move(down));
    }
  }
  int max_level() const { return int(levels.size()) - 1; }
  // x, y in level-0 texels.
  float Sample(double x, double y, int level) const {
    const double scale = kLevelScale[level & 15];
    const double offset = 0.5 * scale - 0.5;
    return levels[std::size_t(level)].Sample(x * scale + offset, y * scale + offset);
  }
  static constexpr double kLevelScale[16] = {1.0,        0.5,        0.25,        0.125,
                                             0.0625,     0.03125,    0.015625,    0.0078125,
                                             1.0 / 256,  1.0 / 512,  1.0 / 1024,  1.0 / 2048,
                                             1.0 / 4096, 1.0 / 8192, 1.0 / 16384, 1.0 / 32768};
};

enum class Kind : std::uint8_t { kBox, kWheel, kTag, kDisc };

// A drawable primitive, fixed on a link.
struct Prim {
  Kind kind = Kind::kBox;
  int link = 0;
  Rigid3d link_from_prim;
  Vec3d half =
      Vec3d::Zero();  // box: half sizes; wheel: (half width, radius); tag: (half extent, cell)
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

struct WheelInfo {
  kinematics::WheelCylinder cyl;
  std::vector<kinematics::CorrectionMarker> markers;
};

}  // namespace

struct Renderer::Impl {
  const kinematics::RoverModel rover;
  const camera::Camera camera;
  RenderOptions opt;
  int w = 0, h = 0;
  // Unit rays in the mount frame, per pixel, in float (half the memory traffic per frame; 1e-7
  // rad is 1e-5 px).
  std::vector<Eigen::Vector3f> rays;
  std::vector<std::array<int, 2>> row_span;  // per row, the valid pixels' [first, last + 1)
  std::vector<std::uint8_t> valid;           // inside the lens' image circle
  Vec3d origin = Vec3d::Zero();              // camera centre in the mount frame
  std::vector<Prim> prims;
  std::vector<std::array<std::uint8_t, 100>> tag_bits;  // 10 x 10, row-major, 1 = white
  std::vector<WheelInfo> wheels;
  MipTexture ground_fine;
  Texture ground_coarse, tread;
  std::vector<std::uint8_t> ground_level;  // mip level of the fine ground texture per pixel
  int tiles_x = 0, tiles_y = 0;
  std::vector<Vec3d> tile_dir;               // cone axis per tile
  std::vector<double> tile_cos;              // cos of the cone half-angle
  std::vector<double> tile_half;             // cone half-angle
  std::vector<Eigen::Vector4d> tile_ground;  // ground hit bbox per tile (xmin, ymin, xmax, ymax)
  std::array<float, 4096> gamma_lut{};       // linear [0, 1] in 4096 steps -> 8-bit
  std::vector<float> gauss;                  // standard normal quantiles, 65536 entries
  // Per-frame work buffers, kept between frames (a Renderer renders one frame at a time).
  mutable std::vector<std::uint32_t> scratch_keys;
  mutable std::vector<std::int8_t> scratch_lit;
  mutable std::vector<std::uint8_t> scratch_edge;
  std::vector<double> tile_sin;
  // Super-tiles of kSuper x kSuper tiles, with cones and ground boxes that bound their tiles':
  // the per-frame culling tests a super-tile first, and its tiles only if that passes.
  int supers_x = 0, supers_y = 0;
  std::vector<Vec3d> super_dir;
  std::vector<double> super_half, super_cos, super_sin;
  std::vector<Eigen::Vector4d> super_ground;

  Impl(const kinematics::RoverModel& r, const camera::Camera& c, const RenderOptions& o)
      : rover(r), camera(c), opt(o), w(c.width()), h(c.height()) {
    BuildRays();
    BuildPrims();
    ground_fine = MipTexture(Texture::Noise(512, opt.seed * 31 + 1, 6, 0.6));
    BuildGroundLevels();
    ground_coarse = Texture::Noise(128, opt.seed * 31 + 2, 4, 0.5);
    tread = Texture::Noise(128, opt.seed * 31 + 3, 4, 0.55);
    BuildTiles();
    for (int i = 0; i < 4096; ++i) gamma_lut[i] = float(255.0 * std::pow(i / 4095.0, 1.0 / 2.2));
    gauss.resize(4096);
    for (int i = 0; i < 4096; ++i) {  // inverse normal CDF by bisection on erf
      const double p = (i + 0.5) / 4096.0;
      double lo = -6, hi = 6;
      for (int k = 0; k < 60; ++k) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
      }
      gauss[i] = float(0.5 * (lo + hi));
    }
  }

  Vec3d Ray(std::size_t i) const { return rays[i].cast<double>(); }

  void BuildRays() {
    const Rigid3d mount_from_cam = rover.cam_from_mount.Inverse();
    origin = mount_from_cam.t;
    rays.assign(std::size_t(w) * h, Eigen::Vector3f::Zero());
    valid.assign(std::size_t(w) * h, 0);
    const double max_angle = 0.5 * opt.lens_fov_deg * kPi / 180.0;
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

  // Per pixel, the mip level whose texels match the pixel's footprint on the ground.
  void BuildGroundLevels() {
    ground_level.assign(std::size_t(w) * h, 0);
    auto ground = [&](std::size_t i, Vec3d* g) {
      const Vec3d d = Ray(i);
      if (!valid[i] || !(d[2] < -1e-9)) return false;
      *g = origin + ((opt.ground_z - origin[2]) / d[2]) * d;
      return true;
    };
    for (int v = 0; v + 1 < h; ++v) {
      for (int u = 0; u + 1 < w; ++u) {
        const std::size_t i = std::size_t(v) * w + u;
        Vec3d g, gu, gv;
        if (!ground(i, &g) || !ground(i + 1, &gu) || !ground(i + std::size_t(w), &gv)) continue;
        const double footprint = std::max((gu - g).norm(), (gv - g).norm()) / kGroundTexel;
        int level = 0;
        while (level < ground_fine.max_level() && footprint > double(2 << level)) ++level;
        ground_level[i] = std::uint8_t(level);
      }
    }
  }

  void BuildPrims() {
    apriltag_family_t* fam = tag36h11_create();
    for (std::size_t l = 0; l < rover.links.size(); ++l) {
      const kinematics::Link& link = rover.links[l];
      for (const auto& b : link.boxes) {
        Prim p;
        p.kind = Kind::kBox;
        p.link = int(l);
        p.link_from_prim = b.link_from_box;
        p.half = 0.5 * b.size;
        p.albedo = Vec3d(b.rgb[0], b.rgb[1], b.rgb[2]);
        p.bound_radius = p.half.norm();
        prims.push_back(p);
      }
      for (const auto& t : link.tags) {
        if (t.id < 0 || t.id >= int(fam->ncodes)) {
          tag36h11_destroy(fam);
          throw std::invalid_argument("tag id " + std::to_string(t.id) + " is not in tag36h11");
        }
        image_u8_t* im = apriltag_to_image(fam, t.id);
        std::array<std::uint8_t, 100> bits{};
        for (int y = 0; y < 10; ++y)
          for (int x = 0; x < 10; ++x)
            bits[std::size_t(y * 10 + x)] = im->buf[y * im->stride + x] > 127 ? 1 : 0;
        image_u8_destroy(im);
        Prim p;
        p.kind = Kind::kTag;
        p.link = int(l);
        p.link_from_prim = t.link_from_tag;
        const double cell = t.size / 8.0;
        p.half = Vec3d(5 * cell, cell, 0);
        p.tag = int(tag_bits.size());
        p.bound_radius = 5 * cell * std::sqrt(2.0);
        tag_bits.push_back(bits);
        prims.push_back(p);
      }
      for (const auto& m : link.colour_markers) {
        Prim p;
        p.kind = Kind::kDisc;
        p.link = int(l);
        // Disc frame: origin at the centre, z along the normal.
        p.link_from_prim.t = m.p_in_link;
        const Vec3d z = m.normal_in_link.normalized();
        const Vec3d x = z.unitOrthogonal(), y = z.cross(x);
        p.link_from_prim.R << x, y, z;
        p.half = Vec3d(m.radius, 0, 0);
        p.albedo = Vec3d(m.rgb[0], m.rgb[1], m.rgb[2]);
        p.bound_radius = m.radius;
        prims.push_back(p);
      }
      if (link.wheel) {
        Prim p;
        p.kind = Kind::kWheel;
        p.link = int(l);
        p.half = Vec3d(0.5 * link.wheel->width, link.wheel->radius, 0);
        p.albedo = Vec3d(0.42, 0.42, 0.44);
        p.wheel = int(wheels.size());
        p.bound_radius = std::hypot(p.half[0], p.half[1]);
        wheels.push_back({*link.wheel, link.correction_markers});
        prims.push_back(p);
      }
    }
    tag36h11_destroy(fam);
    for (Prim& p : prims) {
      p.cull.clear();
      if (p.kind != Kind::kBox) {
        p.cull.push_back({Vec3d::Zero(), p.bound_radius});
        continue;
      }
      // Roughly cubic cells, as wide as the box's second largest extent.
      Vec3d ext = 2 * p.half;
      Vec3d sorted = ext;
      std::sort(sorted.data(), sorted.data() + 3);
      const double cell = std::max(sorted[1], 1e-3);
      int n[3];
      for (int a = 0; a < 3; ++a) n[a] = std::clamp(int(std::ceil(ext[a] / cell - 1e-9)), 1, 64);
      const Vec3d step(ext[0] / n[0], ext[1] / n[1], ext[2] / n[2]);
      const double r = 0.5 * step.norm();
      for (int i = 0; i < n[0]; ++i)
        for (int j = 0; j < n[1]; ++j)
          for (int k = 0; k < n[2]; ++k)
            p.cull.push_back(
                {-p.half + Vec3d((i + 0.5) * step[0], (j + 0.5) * step[1], (k + 0.5) * step[2]),
                 r});
    }
  }

  void BuildTiles() {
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
            const double s = (opt.ground_z - origin[2]) / d[2];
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

  template <typename F>
  void ForSuperTiles(int sx, int sy, F&& f) const {
    for (int ty = sy * kSuper; ty < std::min(tiles_y, (sy + 1) * kSuper); ++ty)
      for (int tx = sx * kSuper; tx < std::min(tiles_x, (sx + 1) * kSuper); ++tx)
        f(std::size_t(ty) * tiles_x + tx);
  }

  template <typename F>
  void ForTilePixels(int tx, int ty, F&& f) const {
    for (int v = ty * kTile; v < std::min(h, (ty + 1) * kTile); ++v)
      for (int u = tx * kTile; u < std::min(w, (tx + 1) * kTile); ++u) f(u, v);
  }

  // --- intersection, in each primitive's own frame -----------------------------------------

  template <bool shade>
  bool Intersect(const Prim& p, const Placed& pl, std::size_t index, const Vec3d& o_m,
                 const Vec3d& d_m, double tmax, Hit* hit) const {
    return IntersectLocal<shade>(p, pl, index, pl.prim_from_mount * o_m, d_m, tmax, hit);
  }

  // `o` is the ray origin already in the primitive's frame (the camera centre's is computed once
  // per frame), `d_m` the direction in the mount frame.
  // `shade`: also the normal, albedo and key of the hit (only the nearest surface needs them).
  template <bool shade>
  bool IntersectLocal(const Prim& p, const Placed& pl, std::size_t index, const Vec3d& o,
                      const Vec3d& d_m, double tmax, Hit* hit) const {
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
            const int col = int(
                std::min<std::int64_t>(9, std::max<std::int64_t>(0, FloorInt(x / p.half[1] + 5))));
            const int row = int(
                std::min<std::int64_t>(9, std::max<std::int64_t>(0, FloorInt(5 - y / p.half[1]))));
            const bool white = tag_bits[std::size_t(p.tag)][std::size_t(row * 10 + col)] != 0;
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

  void ShadeWheel(const Prim& p, const Placed& pl, std::size_t index, const Vec3d& q, int part,
                  Hit* hit) const {
    const WheelInfo& wi = wheels[std::size_t(p.wheel)];
    const double r = p.half[1];
    std::uint32_t feature = 0;
    if (part == 0) {
      const double phi = std::atan2(q[1], q[2]);  // material angle from +z towards +y
      hit->n = pl.mount_from_prim.R * Vec3d(0, q[1], q[2]).normalized();
      const double arc = phi * r;
      const double tex =
          tread.Sample(arc / wi.cyl.tread_scale * 4.0, q[0] / wi.cyl.tread_scale * 4.0);
      double shade = 0.22 + 0.30 * tex;
      if (wi.cyl.grousers > 0) {
        const double f = phi * wi.cyl.grousers / (2 * kPi);
        if (f - double(FloorInt(f)) < 0.22) {
          shade += 0.18;
          feature = 2;
        }
      }
      for (const auto& m : wi.markers) {
        double dphi = phi - m.angle;  // wrap to [-pi, pi]
        dphi -= 2 * kPi * double(FloorInt((dphi + kPi) / (2 * kPi)));
        if (std::abs(dphi * r) <= 0.5 * m.length && std::abs(q[0]) <= 0.5 * m.width) {
          shade = 0.95;
          feature = 1;
        }
      }
      hit->albedo = Vec3d::Constant(shade);
    } else {
      hit->n = pl.mount_from_prim.R * Vec3d(q[0] > 0 ? 1 : -1, 0, 0);
      const double rho = std::sqrt(q[1] * q[1] + q[2] * q[2]), rr = rho / r;
      // cos(5 phi) from cos(phi) = z / rho by the Chebyshev polynomial T5 (no atan2, no cos).
      const double x = rho > 0 ? q[2] / rho : 1.0, x2 = x * x;
      const double spoke = x * (5 + x2 * (-20 + 16 * x2));
      hit->albedo = Vec3d::Constant(rr < 0.35 ? 0.55 : 0.32 + 0.06 * spoke);
      feature = rr < 0.35 ? 4 : 0;
    }
    hit->key = (std::uint32_t(index + 1) << 8) | feature;
  }

  // --- one frame ---------------------------------------------------------------------------

  struct Frame {
    std::vector<Placed> placed;
    std::vector<std::vector<int>> tile_prims;   // camera-ray candidates per tile
    std::vector<std::vector<int>> tile_shadow;  // shadow casters per tile's ground footprint
    std::vector<std::vector<int>> prim_shadow;  // shadow casters per primitive
    GroundPose ground;
    double cos_heading = 1, sin_heading = 0;
    std::vector<Vec3d> centre_from_origin;  // bounding sphere centre - camera centre
  };

  // The primitives posed for a state (no culling lists).
  void PlacePrims(const double* state, Frame* f) const {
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

  // Whether the camera sees `p_in_mount`: nothing of the rover between them (a point on a
  // surface is seen when that surface is the first hit, to 0.1 mm).
  bool Visible(const Frame& f, const Vec3d& p_in_mount) const {
    const Vec3d rel = p_in_mount - origin;
    const double dist = rel.norm();
    if (!(dist > 0)) return false;
    const Vec3d d = rel / dist;
    for (std::size_t i = 0; i < prims.size(); ++i) {
      const Placed& pl = f.placed[i];
      Hit hit;
      if (IntersectLocal<false>(prims[i], pl, i, pl.camera_in_prim, d, dist - 1e-4, &hit))
        return false;
    }
    return true;
  }

  void Place(const double* state, const GroundPose& ground, Frame* f) const {
    PlacePrims(state, f);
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
    const std::size_t nt = tile_dir.size();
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
        for (int sy = 0; sy < supers_y; ++sy) {
          for (int sx = 0; sx < supers_x; ++sx) {
            const std::size_t st = std::size_t(sy) * supers_x + sx;
            if (super_half[st] == 0.0) continue;  // no valid pixel
            const bool view = in_cone(super_dir[st], super_half[st], super_cos[st], super_sin[st]);
            const bool shade = shadows && in_foot(super_ground[st]);
            if (!view && !shade) continue;
            ForSuperTiles(sx, sy, [&](std::size_t t) {
              if (tile_half[t] == 0.0) return;
              std::vector<int>& cand = f->tile_prims[t];
              if (view && (cand.empty() || cand.back() != int(i)) &&
                  in_cone(tile_dir[t], tile_half[t], tile_cos[t], tile_sin[t]))
                cand.push_back(int(i));
              std::vector<int>& casters = f->tile_shadow[t];
              if (shade && (casters.empty() || casters.back() != int(i)) && in_foot(tile_ground[t]))
                casters.push_back(int(i));
            });
          }
        }
      }
    }
  }

  // Whether the segment from `p` towards the sun hits one of `casters`.
  bool Occluded(const Frame& f, const Vec3d& p, const std::vector<int>& casters) const {
    const Vec3d& sun = opt.sun_in_mount;
    for (int i : casters) {
      const Placed& pl = f.placed[std::size_t(i)];
      const Vec3d oc = pl.centre - p;
      const double tc = oc.dot(sun);
      if (tc < -pl.radius) continue;
      if (oc.squaredNorm() - tc * tc > pl.radius * pl.radius) continue;
      Hit hh;
      if (Intersect<false>(prims[std::size_t(i)], pl, std::size_t(i), p, sun, kInf, &hh))
        return true;
    }
    return false;
  }

  // Radiance of the ground seen along `d` (d[2] < 0), its fine texture at mip `level`; the shadow
  // test (against `casters`) as in Trace.
  Vec3d GroundRadiance(const Frame& f, const Vec3d& d, int level, const std::vector<int>* casters,
                       int* sunlit) const {
    const double t = (opt.ground_z - origin[2]) / d[2];
    const double px = origin[0] + t * d[0], py = origin[1] + t * d[1];
    const double c = f.cos_heading, s = f.sin_heading;
    const double wx = f.ground.x + c * px - s * py;
    const double wy = f.ground.y + s * px + c * py;
    const double fine =
        ground_fine.Sample(wx * (1.0 / kGroundTexel), wy * (1.0 / kGroundTexel), level);
    const double coarse = ground_coarse.Sample(wx * 20.0, wy * 20.0);  // 5 cm texels
    const double a = 0.25 + 0.35 * fine + 0.2 * coarse;
    const Vec3d& sun = opt.sun_in_mount;
    double lit = std::max(0.0, sun[2]);
    if (lit > 0 && opt.shadows) {
      if (*sunlit < 0) {
        *sunlit =
            !casters->empty() && Occluded(f, Vec3d(px, py, opt.ground_z + 1e-6), *casters) ? 0 : 1;
      }
      lit *= *sunlit;
    }
    return Vec3d(a * 1.05, a, a * 0.92) * (opt.ambient + opt.sun_intensity * lit);
  }

  // Radiance and edge key of one ray. `*sunlit` < 0: test the shadow and store the result (1 lit,
  // 0 shadowed); >= 0: use it (the sub-samples of a pixel reuse its centre's shadow test).
  Vec3d Trace(const Frame& f, std::size_t tile, const Vec3d& d, std::uint32_t* key, int* sunlit,
              std::ptrdiff_t pixel) const {
    Hit best;
    for (int i : f.tile_prims[tile]) {
      // Bounding sphere first: most candidates of a tile miss most of its rays.
      const Vec3d& oc = f.centre_from_origin[std::size_t(i)];
      const double tc = oc.dot(d);
      const double r = f.placed[std::size_t(i)].radius;
      if (oc.squaredNorm() - tc * tc > r * r || tc + r < 0) continue;
      const Placed& pl = f.placed[std::size_t(i)];
      if (IntersectLocal<false>(prims[std::size_t(i)], pl, std::size_t(i), pl.camera_in_prim, d,
                                best.t, &best))
        best.prim = i;
    }
    if (best.prim >= 0) {  // shade the nearest surface only
      const std::size_t i = std::size_t(best.prim);
      IntersectLocal<true>(prims[i], f.placed[i], i, f.placed[i].camera_in_prim, d, kInf, &best);
    }
    const Vec3d& sun = opt.sun_in_mount;
    if (best.prim >= 0) {
      *key = best.key;
      const Vec3d p = origin + best.t * d;
      double lit = std::max(0.0, best.n.dot(sun));
      if (lit > 0 && opt.shadows) {
        if (*sunlit < 0)
          *sunlit = Occluded(f, p + 1e-6 * best.n, f.prim_shadow[std::size_t(best.prim)]) ? 0 : 1;
        lit *= *sunlit;
      }
      return best.albedo * (opt.ambient + opt.sun_intensity * lit);
    }
    if (d[2] < -1e-9) {
      *key = 0;
      return GroundRadiance(f, d, pixel >= 0 ? ground_level[std::size_t(pixel)] : 0,
                            &f.tile_shadow[tile], sunlit);
    }
    *key = 0;  // sky: like the ground, not an edge worth supersampling (the horizon)
    return Vec3d::Constant(kSky);
  }

  // Ray through a sub-pixel position, interpolated between the neighbouring pixel rays.
  bool SubRay(double u, double v, Vec3d* d) const {
    const int u0 = int(FloorInt(u)), v0 = int(FloorInt(v));
    if (u0 < 0 || v0 < 0 || u0 + 1 >= w || v0 + 1 >= h) {
      Vec3d b;
      if (!camera.Unproject(Vec2d(u, v), &b)) return false;
      *d = rover.cam_from_mount.R.transpose() * b;
      return true;
    }
    const double a = u - u0, b = v - v0;
    const std::size_t i = std::size_t(v0) * w + u0;
    if (!valid[i] || !valid[i + 1] || !valid[i + std::size_t(w)] || !valid[i + std::size_t(w) + 1])
      return false;
    *d = ((1 - a) * (1 - b) * Ray(i) + a * (1 - b) * Ray(i + 1) + (1 - a) * b * Ray(i + w) +
          a * b * Ray(i + w + 1))
             .normalized();
    return true;
  }

  // Renders one instant, handing each pixel's radiance to `sink`: sink.Set(i, L) for a valid
  // pixel (called again for edge pixels once supersampled), sink.Invalid(i) outside the lens.
  template <typename Sink>
  void RenderCore(const double* state, const GroundPose& ground, Sink& sink) const {
    Frame f;
    Place(state, ground, &f);
    std::vector<std::uint32_t>& keys = scratch_keys;
    std::vector<std::int8_t>& lit = scratch_lit;
    keys.resize(std::size_t(w) * h);
    lit.resize(std::size_t(w) * h);
    // Edge pixels: where the surface (or a tag cell, a marker, a grouser) changes between
    // neighbours, found as the keys are written. Edges that touch a tag or a colour marker get the
    // full s x s samples (their positions are what the estimator measures); other edges 2 x 2.
    const int s = std::max(1, opt.supersampling);
    std::vector<std::uint8_t>& edge = scratch_edge;
    edge.assign(std::size_t(w) * h, 0);
    auto level = [&](std::uint32_t a, std::uint32_t b) -> std::uint8_t {
      auto fine = [&](std::uint32_t k) {
        const std::uint32_t prim = k >> 8;
        if (prim == 0 || prim > prims.size()) return false;
        const Kind kind = prims[prim - 1].kind;
        return kind == Kind::kTag || kind == Kind::kDisc;
      };
      return std::uint8_t(fine(a) || fine(b) ? s : std::min(s, 2));
    };
    auto mark = [&](std::size_t i, std::size_t j) {  // j: an already traced valid neighbour
      if (keys[i] == keys[j]) return;
      const std::uint8_t l = level(keys[i], keys[j]);
      edge[i] = std::max(edge[i], l);
      edge[j] = std::max(edge[j], l);
    };
    // Row by row (memory streams in order); the tile only selects the candidate lists.
    for (int v = 0; v < h; ++v) {
      const std::size_t row = std::size_t(v / kTile) * std::size_t(tiles_x);
      const auto [first, end] = row_span[std::size_t(v)];
      for (int u = 0; u < first; ++u) sink.Invalid(std::size_t(v) * w + u);
      for (int u = end; u < w; ++u) sink.Invalid(std::size_t(v) * w + u);
      for (int tx = first / kTile; tx * kTile < end; ++tx) {
        const std::size_t t = row + std::size_t(tx);
        // A tile no part of the rover can appear in sees only ground and sky: no Trace.
        const bool ground_only = f.tile_prims[t].empty();
        for (int u = std::max(first, tx * kTile); u < std::min(end, (tx + 1) * kTile); ++u) {
          const std::size_t i = std::size_t(v) * w + u;
          if (!valid[i]) {
            sink.Invalid(i);
            continue;
          }
          std::uint32_t key = 0;
          int sunlit = -1;
          const Vec3d d = Ray(i);
          if (ground_only) {
            sink.Set(i, d[2] < -1e-9
                            ? GroundRadiance(f, d, ground_level[i], &f.tile_shadow[t], &sunlit)
                            : Vec3d::Constant(kSky));
          } else {
            sink.Set(i, Trace(f, t, d, &key, &sunlit, std::ptrdiff_t(i)));
          }
          keys[i] = key;
          lit[i] = std::int8_t(sunlit);
          if (s > 1) {
            if (u > 0 && valid[i - 1]) mark(i, i - 1);
            if (v > 0 && valid[i - std::size_t(w)]) mark(i, i - std::size_t(w));
          }
        }
      }
    }
    if (s == 1) return;
    for (int v = 0; v < h; ++v) {
      for (int u = row_span[std::size_t(v)][0]; u < row_span[std::size_t(v)][1]; ++u) {
        const std::size_t i = std::size_t(v) * w + u;
        const int n_axis = edge[i];
        if (n_axis < 2) continue;
        const std::size_t t = std::size_t(v / kTile) * tiles_x + std::size_t(u / kTile);
        Vec3d sum = Vec3d::Zero();
        int n = 0;
        for (int sy = 0; sy < n_axis; ++sy) {
          for (int sx = 0; sx < n_axis; ++sx) {
            Vec3d d;
            if (!SubRay(u + (sx + 0.5) / n_axis - 0.5, v + (sy + 0.5) / n_axis - 0.5, &d)) continue;
            std::uint32_t key;
            int sunlit = lit[i];
            sum += Trace(f, t, d, &key, &sunlit, std::ptrdiff_t(i));
            ++n;
          }
        }
        if (n > 0) sink.Set(i, Vec3d(sum / n));
      }
    }
  }

  struct RadianceSink {
    std::vector<float>* out;
    void Set(std::size_t i, const Vec3d& L) {
      float* o = &(*out)[i * 3];
      o[0] = float(L[0]);
      o[1] = float(L[1]);
      o[2] = float(L[2]);
    }
    void Invalid(std::size_t i) {
      float* o = &(*out)[i * 3];
      o[0] = o[1] = o[2] = 0.0f;
    }
  };

  // Exposure, gamma, sensor noise and 8-bit quantisation, pixel by pixel, straight into the image
  // (no radiance buffer in between).
  struct ImageSink {
    const Impl* impl;
    Image* img;
    double exposure;
    std::uint64_t fseed;
    float sigma;
    void Set(std::size_t i, const Vec3d& L) {
      const std::uint64_t r = SplitMix(fseed ^ (i * 0xD6E8FEB86659FD93ull));
      std::uint8_t dns[3];
      for (int c = 0; c < 3; ++c) {
        const double lin = std::min(1.0, std::max(0.0, L[c] * exposure));
        float dn = impl->gamma_lut[std::size_t(lin * 4095.0 + 0.5)];
        if (sigma > 0) dn += sigma * impl->gauss[(r >> (20 * c)) & 0xFFF];
        dns[c] = std::uint8_t(std::min(255.0f, std::max(0.0f, dn + 0.5f)));
      }
      std::uint8_t* o = img->rgb.data() + i * 3;  // one store of the pixel: no aliasing reloads
      o[0] = dns[0];
      o[1] = dns[1];
      o[2] = dns[2];
    }
    void Invalid(std::size_t i) { img->rgb[i * 3] = img->rgb[i * 3 + 1] = img->rgb[i * 3 + 2] = 0; }
  };

  ImageSink MakeImageSink(const FrameLighting& light, std::uint64_t frame, Image* out) const {
    out->width = w;
    out->height = h;
    out->rgb.resize(std::size_t(w) * h * 3);
    return ImageSink{this, out, light.exposure, SplitMix(opt.seed * 0x9E37ull + frame),
                     float(opt.noise_sigma)};
  }

  void RenderImage(const double* state, const GroundPose& ground, const FrameLighting& light,
                   std::uint64_t frame, Image* out) const {
    ImageSink sink = MakeImageSink(light, frame, out);
    RenderCore(state, ground, sink);
  }

  void RenderRadiance(const double* state, const GroundPose& ground,
                      std::vector<float>* out) const {
    out->resize(std::size_t(w) * h * 3);
    RadianceSink sink{out};
    RenderCore(state, ground, sink);
  }

  void Finish(const std::vector<float>& radiance, const FrameLighting& light, std::uint64_t frame,
              Image* out) const {
    ImageSink sink = MakeImageSink(light, frame, out);
    for (std::size_t i = 0; i < std::size_t(w) * h; ++i) {
      if (!valid[i]) {
        sink.Invalid(i);
      } else {
        sink.Set(i, Vec3d(radiance[i * 3], radiance[i * 3 + 1], radiance[i * 3 + 2]));
      }
    }
  }
};

Renderer::Renderer(const kinematics::RoverModel& rover, const camera::Camera& camera,
                   const RenderOptions& options)
    : options_(options), impl_(std::make_unique<Impl>(rover, camera, options)) {}

Renderer::~Renderer() = default;

Image Renderer::Render(const double* state, const GroundPose& ground, const FrameLighting& light,
                       std::uint64_t frame_index) const {
  // The radiance buffer is kept between frames: allocating 15 MB per frame costs page faults.
  Image im;
  Render(state, ground, light, frame_index, &im);
  return im;
}

void Renderer::Render(const double* state, const GroundPose& ground, const FrameLighting& light,
                      std::uint64_t frame_index, Image* out) const {
  impl_->RenderImage(state, ground, light, frame_index, out);
}

std::vector<bool> Renderer::Visible(const double* state,
                                    const std::vector<Vec3d>& points_in_mount) const {
  Impl::Frame f;
  impl_->PlacePrims(state, &f);
  std::vector<bool> out;
  out.reserve(points_in_mount.size());
  for (const Vec3d& p : points_in_mount) out.push_back(impl_->Visible(f, p));
  return out;
}

Image Renderer::RenderBlurred(const std::vector<std::vector<double>>& states,
                              const std::vector<GroundPose>& grounds, const FrameLighting& light,
                              std::uint64_t frame_index) const {
  if (states.empty() || states.size() != grounds.size())
    throw std::invalid_argument("RenderBlurred: need one ground pose per state, at least one");
  std::vector<float> sum, one;
  for (std::size_t k = 0; k < states.size(); ++k) {
    impl_->RenderRadiance(states[k].data(), grounds[k], &one);
    if (sum.empty()) {
      sum = one;
    } else {
      for (std::size_t i = 0; i < sum.size(); ++i) sum[i] += one[i];
    }
  }
  const float inv = 1.0f / float(states.size());
  for (float& v : sum) v *= inv;
  Image im;
  impl_->Finish(sum, light, frame_index, &im);
  return im;
}

}  // namespace optikin::sim

// The renderer's orchestration: the scene, the ground, the camera's rays and the sensor built
// once; per frame, the primitives placed and culled (culling.h), every pixel traced (shading.h),
// edge pixels supersampled, and the radiance handed to the sensor (sensor.h) or summed for
// motion blur.
#include "optikin/sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "culling.h"
#include "scene.h"
#include "sensor.h"
#include "shading.h"

namespace optikin::sim {

struct Renderer::Impl {
  const kinematics::RoverModel rover;
  const camera::Camera camera;
  RenderOptions opt;
  int w = 0, h = 0;
  // Each holds references to those before it.
  Scene scene;
  Ground ground_textures;
  CameraRays rays;
  Shading shading;
  Sensor sensor;
  // Per-frame work buffers, kept between frames (a Renderer renders one frame at a time).
  mutable std::vector<std::uint32_t> scratch_keys;
  mutable std::vector<std::int8_t> scratch_lit;
  mutable std::vector<std::uint8_t> scratch_edge;

  Impl(const kinematics::RoverModel& r, const camera::Camera& c, const RenderOptions& o)
      : rover(r),
        camera(c),
        opt(o),
        w(c.width()),
        h(c.height()),
        scene(Scene::Build(rover, opt.seed)),
        ground_textures(opt.seed),
        rays(rover, camera, opt, ground_textures.fine.max_level()),
        shading(scene, rays, ground_textures, opt),
        sensor(camera.response()) {}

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
    if (!rays.valid[i] || !rays.valid[i + 1] || !rays.valid[i + std::size_t(w)] ||
        !rays.valid[i + std::size_t(w) + 1])
      return false;
    *d = ((1 - a) * (1 - b) * rays.Ray(i) + a * (1 - b) * rays.Ray(i + 1) +
          (1 - a) * b * rays.Ray(i + w) + a * b * rays.Ray(i + w + 1))
             .normalized();
    return true;
  }

  // Renders one instant, handing each pixel's radiance to `sink`: sink.Set(i, L) for a rays.valid
  // pixel (called again for edge pixels once supersampled), sink.Invalid(i) outside the lens.
  template <typename Sink>
  void RenderCore(const double* state, const GroundPose& ground, Sink& sink) const {
    Frame f;
    Place(scene, rover, rays, opt, state, ground, &f);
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
        if (prim == 0 || prim > scene.prims.size()) return false;
        const Kind kind = scene.prims[prim - 1].kind;
        return kind == Kind::kTag || kind == Kind::kDisc;
      };
      return std::uint8_t(fine(a) || fine(b) ? s : std::min(s, 2));
    };
    auto mark = [&](std::size_t i, std::size_t j) {  // j: an already traced rays.valid neighbour
      if (keys[i] == keys[j]) return;
      const std::uint8_t l = level(keys[i], keys[j]);
      edge[i] = std::max(edge[i], l);
      edge[j] = std::max(edge[j], l);
    };
    // Row by row (memory streams in order); the tile only selects the candidate lists.
    for (int v = 0; v < h; ++v) {
      const std::size_t row = std::size_t(v / kTile) * std::size_t(rays.tiles_x);
      const auto [first, end] = rays.row_span[std::size_t(v)];
      for (int u = 0; u < first; ++u) sink.Invalid(std::size_t(v) * w + u);
      for (int u = end; u < w; ++u) sink.Invalid(std::size_t(v) * w + u);
      for (int tx = first / kTile; tx * kTile < end; ++tx) {
        const std::size_t t = row + std::size_t(tx);
        // A tile no part of the rover can appear in sees only ground and sky: no Trace.
        const bool ground_only = f.tile_prims[t].empty();
        for (int u = std::max(first, tx * kTile); u < std::min(end, (tx + 1) * kTile); ++u) {
          const std::size_t i = std::size_t(v) * w + u;
          if (!rays.valid[i]) {
            sink.Invalid(i);
            continue;
          }
          std::uint32_t key = 0;
          int sunlit = -1;
          const Vec3d d = rays.Ray(i);
          if (ground_only) {
            sink.Set(i, d[2] < -1e-9 ? shading.GroundRadiance(f, d, rays.ground_level[i],
                                                              &f.tile_shadow[t], &sunlit)
                                     : Vec3d::Constant(kSky));
          } else {
            sink.Set(i, shading.Trace(f, t, d, &key, &sunlit, std::ptrdiff_t(i)));
          }
          keys[i] = key;
          lit[i] = std::int8_t(sunlit);
          if (s > 1) {
            if (u > 0 && rays.valid[i - 1]) mark(i, i - 1);
            if (v > 0 && rays.valid[i - std::size_t(w)]) mark(i, i - std::size_t(w));
          }
        }
      }
    }
    if (s == 1) return;
    for (int v = 0; v < h; ++v) {
      for (int u = rays.row_span[std::size_t(v)][0]; u < rays.row_span[std::size_t(v)][1]; ++u) {
        const std::size_t i = std::size_t(v) * w + u;
        const int n_axis = edge[i];
        if (n_axis < 2) continue;
        const std::size_t t = std::size_t(v / kTile) * rays.tiles_x + std::size_t(u / kTile);
        Vec3d sum = Vec3d::Zero();
        int n = 0;
        for (int sy = 0; sy < n_axis; ++sy) {
          for (int sx = 0; sx < n_axis; ++sx) {
            Vec3d d;
            if (!SubRay(u + (sx + 0.5) / n_axis - 0.5, v + (sy + 0.5) / n_axis - 0.5, &d)) continue;
            std::uint32_t key;
            int sunlit = lit[i];
            sum += shading.Trace(f, t, d, &key, &sunlit, std::ptrdiff_t(i));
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

  void RenderImage(const double* state, const GroundPose& ground, const FrameLighting& light,
                   std::uint64_t frame, Image* out) const {
    ImageSink sink = MakeImageSink(sensor, opt, w, h, light, frame, out);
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
    ImageSink sink = MakeImageSink(sensor, opt, w, h, light, frame, out);
    for (std::size_t i = 0; i < std::size_t(w) * h; ++i) {
      if (!rays.valid[i]) {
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
  Frame f;
  PlacePrims(impl_->scene, impl_->rover, impl_->rays.origin, state, &f);
  std::vector<bool> out;
  out.reserve(points_in_mount.size());
  for (const Vec3d& p : points_in_mount)
    out.push_back(sim::Visible(impl_->scene, impl_->rays.origin, f, p));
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

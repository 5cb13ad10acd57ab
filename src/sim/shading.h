// Shading and shadows: the radiance a camera ray brings back from the rover or the ground,
// lit by a sun (cast shadows tested against the frame's shadow casters, culling.h) and by the
// sky's ambient light, the ground textured with two scales of regolith noise.
#pragma once

#include <cstdint>
#include <vector>

#include "culling.h"
#include "optikin/sim/renderer.h"
#include "scene.h"
#include "texture.h"

namespace optikin::sim {

constexpr double kSky = 0.01;  // radiance of the sky (beyond the horizon)

// The ground's textures: fine regolith (2 mm texels, mip-mapped) and 5 cm patches.
struct Ground {
  MipTexture fine;
  Texture coarse;
  explicit Ground(std::uint64_t seed)
      : fine(Texture::Noise(512, seed * 31 + 1, 6, 0.6)),
        coarse(Texture::Noise(128, seed * 31 + 2, 4, 0.5)) {}
};

class Shading {
 public:
  // All four must outlive it.
  Shading(const Scene& scene, const CameraRays& rays, const Ground& ground,
          const RenderOptions& options)
      : scene_(scene), rays_(rays), ground_(ground), opt_(options) {}

  // Whether the segment from `p` towards the sun hits one of `casters`.
  bool Occluded(const Frame& f, const Vec3d& p, const std::vector<int>& casters) const;
  // Radiance of the ground seen along `d` (d[2] < 0), its fine texture at mip `level`; the shadow
  // test (against `casters`) as in Trace.
  Vec3d GroundRadiance(const Frame& f, const Vec3d& d, int level, const std::vector<int>* casters,
                       int* sunlit) const;
  // Radiance and edge key of one ray. `*sunlit` < 0: test the shadow and store the result (1 lit,
  // 0 shadowed); >= 0: use it (the sub-samples of a pixel reuse its centre's shadow test).
  Vec3d Trace(const Frame& f, std::size_t tile, const Vec3d& d, std::uint32_t* key, int* sunlit,
              std::ptrdiff_t pixel) const;

 private:
  const Scene& scene_;
  const CameraRays& rays_;
  const Ground& ground_;
  const RenderOptions& opt_;
};

}  // namespace optikin::sim

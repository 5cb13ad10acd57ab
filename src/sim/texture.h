// The renderer's procedural textures: tileable multi-octave value noise, sampled bilinearly with
// wrap-around, and its mip levels so that a pixel seeing many texels of far ground samples their
// average. Deterministic for a seed; no global state.
#pragma once

#include <cstdint>
#include <vector>

namespace optikin::sim {

// floor() as an integer without a libm call (baseline x86-64 has no SSE4.1 roundsd). Valid for
// |x| < 2^62.
inline std::int64_t FloorInt(double x) {
  const std::int64_t i = std::int64_t(x);
  return i - std::int64_t(x < double(i));
}

inline std::uint64_t SplitMix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A hash of a lattice point and a seed, uniform in [0, 1).
inline double Hash01(std::int64_t x, std::int64_t y, std::uint64_t seed) {
  const std::uint64_t h = SplitMix(seed ^ SplitMix(std::uint64_t(x) * 0x632BE59BD9B4E019ull ^
                                                   std::uint64_t(y) * 0x8CB92BA72F3D8DD7ull));
  return double(h >> 11) * (1.0 / 9007199254740992.0);
}

// Tileable multi-octave value noise in [0, 1], n x n texels.
struct Texture {
  int n = 0;
  std::vector<float> v;
  // n a power of two; `octaves` from coarse to fine, each `persistence` times the last's weight.
  static Texture Noise(int n, std::uint64_t seed, int octaves, double persistence);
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
  explicit MipTexture(Texture base = {});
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

}  // namespace optikin::sim

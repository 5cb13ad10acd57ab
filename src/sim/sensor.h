// Camera effects: the exposure gain, the camera's response (its file's `response`: gamma 2.2,
// sRGB or linear), Gaussian read noise and 8-bit quantisation, applied pixel by pixel as the
// renderer hands over each radiance.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "optikin/camera/response.h"
#include "optikin/core/image.h"
#include "optikin/sim/renderer.h"
#include "texture.h"

namespace optikin::sim {

// The tables the pixel pipeline reads.
struct Sensor {
  std::array<float, 4096> gamma_lut{};  // linear [0, 1] in 4096 steps -> 8-bit code
  std::vector<float> gauss;             // standard normal quantiles, 4096 entries
  explicit Sensor(const camera::Response& response);
};

// Exposure, gamma, sensor noise and 8-bit quantisation, pixel by pixel, straight into the image
// (no radiance buffer in between). Each pixel's noise from a hash of the frame's seed and its
// index: deterministic, and independent of the order pixels are written in.
struct ImageSink {
  const Sensor* sensor;
  Image* img;
  double exposure;
  std::uint64_t fseed;
  float sigma;
  void Set(std::size_t i, const Vec3d& L) {
    const std::uint64_t r = SplitMix(fseed ^ (i * 0xD6E8FEB86659FD93ull));
    std::uint8_t dns[3];
    for (int c = 0; c < 3; ++c) {
      const double lin = std::min(1.0, std::max(0.0, L[c] * exposure));
      float dn = sensor->gamma_lut[std::size_t(lin * 4095.0 + 0.5)];
      if (sigma > 0) dn += sigma * sensor->gauss[(r >> (20 * c)) & 0xFFF];
      dns[c] = std::uint8_t(std::min(255.0f, std::max(0.0f, dn + 0.5f)));
    }
    std::uint8_t* o = img->rgb.data() + i * 3;  // one store of the pixel: no aliasing reloads
    o[0] = dns[0];
    o[1] = dns[1];
    o[2] = dns[2];
  }
  void Invalid(std::size_t i) { img->rgb[i * 3] = img->rgb[i * 3 + 1] = img->rgb[i * 3 + 2] = 0; }
};

// A w x h image for frame `frame` of a render with `options`, and the sink that fills it.
ImageSink MakeImageSink(const Sensor& sensor, const RenderOptions& options, int w, int h,
                        const FrameLighting& light, std::uint64_t frame, Image* out);

}  // namespace optikin::sim

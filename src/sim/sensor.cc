#include "sensor.h"

#include <cmath>

namespace optikin::sim {

Sensor::Sensor(const camera::Response& response) {
  for (int i = 0; i < 4096; ++i) gamma_lut[i] = float(255.0 * response.FromLinear(i / 4095.0));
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

ImageSink MakeImageSink(const Sensor& sensor, const RenderOptions& options, int w, int h,
                        const FrameLighting& light, std::uint64_t frame, Image* out) {
  out->width = w;
  out->height = h;
  out->rgb.resize(std::size_t(w) * h * 3);
  return ImageSink{&sensor, out, light.exposure, SplitMix(options.seed * 0x9E37ull + frame),
                   float(options.noise_sigma)};
}

}  // namespace optikin::sim

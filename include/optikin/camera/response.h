// A camera's response: how a pixel's code value relates to the light that reached it. A sensor
// with a linear output, an sRGB-encoded one or one with a plain gamma give the same scene
// different code values, and the edges the image layer fits sit where the light steps halfway:
// reading a linear camera's frames with the gamma 2.2 optikin assumed before put every tag
// corner ~0.24 px outward (docs/camera-formats.md, "The response"). Plain math, no images.
#pragma once

#include <cmath>
#include <string>

namespace optikin::camera {

struct Response {
  enum class Curve { kGamma, kSrgb, kLinear };
  Curve curve = Curve::kGamma;
  double gamma = 2.2;      // kGamma: code = light^(1 / gamma)
  bool specified = false;  // the camera file says so (else optikin's default, gamma 2.2)

  // Light [0, 1] from a code value [0, 1], and back.
  double ToLinear(double code) const {
    switch (curve) {
      case Curve::kLinear:
        return code;
      case Curve::kSrgb:
        return code <= 0.04045 ? code / 12.92 : std::pow((code + 0.055) / 1.055, 2.4);
      case Curve::kGamma:
        break;
    }
    return std::pow(code, gamma);
  }
  double FromLinear(double light) const {
    switch (curve) {
      case Curve::kLinear:
        return light;
      case Curve::kSrgb:
        return light <= 0.0031308 ? 12.92 * light : 1.055 * std::pow(light, 1 / 2.4) - 0.055;
      case Curve::kGamma:
        break;
    }
    return std::pow(light, 1.0 / gamma);
  }
};

// "linear", "srgb" or "gamma G" (the spelling ParseResponse reads).
std::string ResponseName(const Response& response);
// "linear", "srgb", "gamma G" or "gamma:G" (G in [1, 4]), case-insensitive; `specified` set.
// Throws std::invalid_argument saying what is expected.
Response ParseResponse(const std::string& text);

}  // namespace optikin::camera

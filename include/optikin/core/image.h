// A plain 8-bit RGB image buffer, the one image type outside the image-processing edge: the
// renderer produces it, the log writer stores it. No OpenCV here.
#pragma once

#include <cstdint>
#include <vector>

namespace optikin {

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, 3 bytes per pixel
  std::uint8_t* at(int u, int v) {
    return &rgb[(std::size_t(v) * std::size_t(width) + std::size_t(u)) * 3];
  }
  const std::uint8_t* at(int u, int v) const {
    return &rgb[(std::size_t(v) * std::size_t(width) + std::size_t(u)) * 3];
  }
};

}  // namespace optikin

#include "morphology.h"

#include <algorithm>
#include <vector>

namespace optikin::measure {
namespace {

// Separable: the square's minimum (maximum) is the minimum over its rows of each row's minimum
// over its columns. Each pass takes one shifted copy at a time, so its loops vectorise.
template <typename Op>
void MorphSquareWith(Op op, const std::uint8_t* src, std::size_t src_stride, int width, int height,
                     int half, std::uint8_t* dst, std::size_t dst_stride) {
  const std::size_t w = std::size_t(width);
  std::vector<std::uint8_t> rows(w * std::size_t(height));  // the rows' minima
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* in = src + std::size_t(y) * src_stride;
    std::uint8_t* out = &rows[std::size_t(y) * w];
    std::copy(in, in + w, out);
    for (int d = 1; d <= std::min(half, width - 1); ++d) {
      for (int x = d; x < width; ++x) out[x] = op(out[x], in[x - d]);
      for (int x = 0; x + d < width; ++x) out[x] = op(out[x], in[x + d]);
    }
  }
  for (int y = 0; y < height; ++y) {
    std::uint8_t* out = dst + std::size_t(y) * dst_stride;
    const std::uint8_t* mid = &rows[std::size_t(y) * w];
    std::copy(mid, mid + w, out);
    for (int k = std::max(0, y - half); k <= std::min(height - 1, y + half); ++k) {
      if (k == y) continue;
      const std::uint8_t* r = &rows[std::size_t(k) * w];
      for (std::size_t x = 0; x < w; ++x) out[x] = op(out[x], r[x]);
    }
  }
}

}  // namespace

void MorphSquare(MorphOp op, const std::uint8_t* src, std::size_t src_stride, int width, int height,
                 int half, std::uint8_t* dst, std::size_t dst_stride) {
  if (width <= 0 || height <= 0) return;
  half = std::max(half, 0);
  if (op == MorphOp::kErode)
    MorphSquareWith([](std::uint8_t a, std::uint8_t b) { return std::min(a, b); }, src, src_stride,
                    width, height, half, dst, dst_stride);
  else
    MorphSquareWith([](std::uint8_t a, std::uint8_t b) { return std::max(a, b); }, src, src_stride,
                    width, height, half, dst, dst_stride);
}

}  // namespace optikin::measure

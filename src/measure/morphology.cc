#include "morphology.h"

#include <algorithm>
#include <vector>

namespace optikin::measure {
namespace {

// Separable: the square's minimum (maximum) is the minimum over its rows of each row's minimum
// over its columns. Each pass pads the image with the operation's neutral value (so pixels
// outside take no part), then runs over it as one flat array, one shifted copy at a time: long
// loops without branches or aliasing, which vectorise (the tread masks' rows are only 55 cells).
template <typename Op>
void MorphSquareWith(Op op, std::uint8_t neutral, const std::uint8_t* src, std::size_t src_stride,
                     int width, int height, int half, std::uint8_t* dst, std::size_t dst_stride) {
  const std::size_t w = std::size_t(width), h = std::size_t(height), r = std::size_t(half);
  const std::size_t pw = w + 2 * r;  // a padded row
  const std::size_t n = pw * h;
  // Rows padded by `half` each side (and the last row's window read past its end).
  std::vector<std::uint8_t> padded(n + 2 * r, neutral);
  for (std::size_t y = 0; y < h; ++y)
    std::copy(src + y * src_stride, src + y * src_stride + w, &padded[y * pw + r]);
  // The rows' minima: at y * pw + x, over padded[y * pw + x .. + 2 half] (src columns
  // x - half .. x + half), within `half` padded rows above and below for the second pass.
  std::vector<std::uint8_t> rows(n + 2 * r * pw, neutral);
  {
    const std::uint8_t* __restrict in = padded.data();
    std::uint8_t* __restrict out = rows.data() + r * pw;
    std::copy(in, in + n, out);
    for (std::size_t d = 1; d <= 2 * r; ++d)
      for (std::size_t i = 0; i < n; ++i) out[i] = op(out[i], in[i + d]);
  }
  // The columns' minima of those: at y * pw + x, over rows y - half .. y + half.
  std::vector<std::uint8_t> cols(n);
  {
    const std::uint8_t* __restrict in = rows.data();
    std::uint8_t* __restrict out = cols.data();
    std::copy(in, in + n, out);
    for (std::size_t k = 1; k <= 2 * r; ++k) {
      const std::uint8_t* __restrict row = in + k * pw;
      for (std::size_t i = 0; i < n; ++i) out[i] = op(out[i], row[i]);
    }
  }
  for (std::size_t y = 0; y < h; ++y)
    std::copy(&cols[y * pw], &cols[y * pw] + w, dst + y * dst_stride);
}

}  // namespace

void MorphSquare(MorphOp op, const std::uint8_t* src, std::size_t src_stride, int width, int height,
                 int half, std::uint8_t* dst, std::size_t dst_stride) {
  if (width <= 0 || height <= 0) return;
  half = std::max(half, 0);
  if (op == MorphOp::kErode)
    MorphSquareWith([](std::uint8_t a, std::uint8_t b) { return a < b ? a : b; }, 255, src,
                    src_stride, width, height, half, dst, dst_stride);
  else
    MorphSquareWith([](std::uint8_t a, std::uint8_t b) { return a > b ? a : b; }, 0, src,
                    src_stride, width, height, half, dst, dst_stride);
}

}  // namespace optikin::measure

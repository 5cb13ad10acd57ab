// Erosion and dilation by a square, for the measurer's masks. OpenCV's cv::erode and
// cv::dilate build a filter engine on every call: ~17 us for an 11 x 11 square on a 168 x 55
// tread mask, and most of the cost on a 27 x 27 colour-marker window. These take a fraction of
// that and give the same pixels.
#pragma once

#include <cstddef>
#include <cstdint>

namespace optikin::measure {

enum class MorphOp { kErode, kDilate };

// The minimum (kErode) or maximum (kDilate) of `src` over the (2 half + 1) x (2 half + 1)
// square around each pixel, pixels outside the image taking no part: what cv::erode and
// cv::dilate give with a MORPH_RECT element of that size (or the default 3 x 3 element and
// `half` iterations) and their default border. Rows start `src_stride` and `dst_stride` bytes
// apart; `dst` may be `src`. A `half` of 0 copies.
void MorphSquare(MorphOp op, const std::uint8_t* src, std::size_t src_stride, int width, int height,
                 int half, std::uint8_t* dst, std::size_t dst_stride);

}  // namespace optikin::measure

// Erosion and dilation by a square, for the measurer's masks. OpenCV's cv::erode and
// cv::dilate build a filter engine on every call, which is most of their cost on the measurer's
// small masks. These give the same pixels in half the time on a tread mask (the flow's 11 x 11
// on 55 x 168 cells: 6.5 us against 12.7) and a fifth on a colour marker's 27 x 27 window
// (0.3-0.6 us against 1.6-2.5): optikin_measure_bench's BM_MorphSquare and BM_CvErode.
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

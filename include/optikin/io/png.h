// A fast decoder for the PNG files cameras and optikin's renderer write: 8-bit RGB or grey,
// not interlaced. Decoding a 1280 x 1024 frame through OpenCV's libpng takes longer than
// measuring and estimating it; this reads the same files 2-3 times faster (libdeflate's inflate,
// the row filters undone in one pass, RGB written straight into the Image). docs/pipeline.md,
// "Decoding".
//
// It decodes only what it is sure of. Any other PNG (palette, 16-bit, alpha, transparency,
// interlaced, an unknown critical chunk) and any file that is not whole (a CRC, the zlib stream
// or its checksum, a filter byte, the amount of image data) is left to OpenCV, which decodes it
// or says it cannot: the result is the same image, byte for byte, as through OpenCV
// (cv::IMREAD_COLOR, grey replicated to the three channels).
#pragma once

#include <cstddef>
#include <cstdint>

#include "optikin/core/image.h"

namespace optikin::io {

// True: `data` was a PNG this decoder reads, and `*image` holds it. False: it is not (or is
// damaged); `*image` is unspecified and the file is for OpenCV to judge.
bool DecodePngFast(const std::uint8_t* data, std::size_t size, Image* image);

}  // namespace optikin::io

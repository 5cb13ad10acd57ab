// libFuzzer target: the fast PNG decoder (src/io/png.cc). The decoder either refuses a file
// (OpenCV then judges it) or returns exactly the image OpenCV returns for it (cv::IMREAD_COLOR,
// as RGB); anything else is a bug. First byte:
//   p  the rest is the file, as it is (the CRCs stop most changes at the chunk they hit);
//   c  the rest is the file, each chunk's CRC made right first (so the search reaches the
//      chunk layout, the header and the zlib stream);
//   anything else: the next three bytes are the width (1-64), the height (1-64) and grey or RGB
//      (odd, even), the rest the scanlines (filter byte and row, cut or zero-padded to the
//      image's size); the file is built around them with a good zlib stream, so the search
//      reaches the row filters.
#include <libdeflate.h>

#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "fuzz.h"
#include "optikin/io/png.h"

namespace {

using Bytes = std::vector<std::uint8_t>;

void Put32(std::uint32_t x, std::uint8_t* p) {
  for (int k = 0; k < 4; ++k) p[k] = std::uint8_t(x >> (24 - 8 * k));
}

void PutChunk(const char* type, const Bytes& body, Bytes* png) {
  const std::size_t at = png->size();
  png->resize(at + 12 + body.size());
  Put32(std::uint32_t(body.size()), &(*png)[at]);
  std::memcpy(&(*png)[at + 4], type, 4);
  if (!body.empty()) std::memcpy(&(*png)[at + 8], body.data(), body.size());
  Put32(std::uint32_t(libdeflate_crc32(0, &(*png)[at + 4], body.size() + 4)),
        &(*png)[at + 8 + body.size()]);
}

void FixCrcs(Bytes* png) {
  std::size_t at = 8;
  while (png->size() >= at + 12) {
    const std::uint8_t* p = &(*png)[at];
    const std::size_t n = std::size_t(p[0]) << 24 | std::size_t(p[1]) << 16 |
                          std::size_t(p[2]) << 8 | std::size_t(p[3]);
    if (n > png->size() - at - 12) return;
    Put32(std::uint32_t(libdeflate_crc32(0, p + 4, n + 4)), &(*png)[at + 8 + n]);
    at += 12 + n;
  }
}

Bytes Built(const std::uint8_t* data, std::size_t size) {
  if (size < 3) return {};
  const int width = 1 + data[0] % 64, height = 1 + data[1] % 64, colour = data[2] % 2 ? 0 : 2;
  const std::size_t row = std::size_t(width) * (colour == 2 ? 3 : 1) + 1;
  Bytes raw(data + 3, data + size);
  raw.resize(row * std::size_t(height), 0);
  libdeflate_compressor* c = libdeflate_alloc_compressor(1);
  Bytes z(libdeflate_zlib_compress_bound(c, raw.size()));
  z.resize(libdeflate_zlib_compress(c, raw.data(), raw.size(), z.data(), z.size()));
  libdeflate_free_compressor(c);
  Bytes png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  Bytes header(13, 0);
  Put32(std::uint32_t(width), &header[0]);
  Put32(std::uint32_t(height), &header[4]);
  header[8] = 8;
  header[9] = std::uint8_t(colour);
  PutChunk("IHDR", header, &png);
  PutChunk("IDAT", z, &png);
  PutChunk("IEND", {}, &png);
  return png;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  Bytes png;
  if (data[0] == 'p' || data[0] == 'c') {
    png.assign(data + 1, data + size);
    if (data[0] == 'c') FixCrcs(&png);
  } else {
    png = Built(data + 1, size - 1);
  }
  optikin::Image image;
  if (!optikin::io::DecodePngFast(png.data(), png.size(), &image)) return 0;
  const std::size_t n = std::size_t(image.width) * std::size_t(image.height) * 3;
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != n)
    optikin::fuzz::Fail("the decoded image's buffer does not match its size", "");
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(png, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    optikin::fuzz::Fail("OpenCV throws on a PNG the fast decoder read", e.what());
  }
  if (bgr.empty()) optikin::fuzz::Fail("OpenCV refuses a PNG the fast decoder read", "");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  if (rgb.cols != image.width || rgb.rows != image.height || !rgb.isContinuous() ||
      std::memcmp(rgb.data, image.rgb.data(), n) != 0)
    optikin::fuzz::Fail("the fast decoder's image differs from OpenCV's",
                        std::to_string(image.width) + " x " + std::to_string(image.height));
  return 0;
}

#include "optikin/io/png.h"

#include <libdeflate.h>

#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

namespace optikin::io {
namespace {

std::uint32_t BigEndian32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 |
         std::uint32_t(p[3]);
}

bool IsType(const std::uint8_t* type, const char* name) { return std::memcmp(type, name, 4) == 0; }

// Chunks that change nothing in what OpenCV returns and that libpng reads without complaint
// whatever they hold; and any other ancillary chunk libpng does not know (it skips them). Not
// here: critical chunks (IHDR again, PLTE, unknown ones), transparency (tRNS), eXIf (OpenCV may
// turn the image by its orientation), and the known chunks libpng checks (bKGD, hIST, sPLT, ...).
bool Ignorable(const std::uint8_t* type) {
  for (int k = 0; k < 4; ++k)
    if (!((type[k] >= 'A' && type[k] <= 'Z') || (type[k] >= 'a' && type[k] <= 'z')))
      return false;                         // libpng refuses the file
  if ((type[0] & 0x20) == 0) return false;  // critical
  static const char* const kSkipped[] = {"tEXt", "zTXt", "iTXt", "tIME", "pHYs",
                                         "gAMA", "cHRM", "sRGB", "iCCP", "sBIT"};
  static const char* const kKnown[] = {"bKGD", "eXIf", "hIST", "oFFs", "pCAL", "sCAL",
                                       "sPLT", "tRNS", "sTER", "fRAc", "gIFg", "gIFt",
                                       "gIFx", "dSIG", "acTL", "fcTL", "fdAT"};
  for (const char* name : kSkipped)
    if (IsType(type, name)) return true;
  for (const char* name : kKnown)
    if (IsType(type, name)) return false;
  return true;
}

// libpng's own limits (PNG_USER_WIDTH_MAX, PNG_USER_HEIGHT_MAX) and a size OpenCV reads without
// complaint: anything larger is OpenCV's to accept or refuse.
constexpr std::uint32_t kMaxSide = 1000000;
constexpr std::size_t kMaxBytes = std::size_t(1) << 30;

std::uint8_t Paeth(int a, int b, int c) {
  const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
  return std::uint8_t(pa <= pb && pa <= pc ? a : pb <= pc ? b : c);
}

// Undoes one row's filter (PNG specification, section 9): `in` the filtered bytes, `up` the
// previous row already unfiltered (zeros above the first row), `out` this row. False for a
// filter type that does not exist.
template <int kBpp>
bool Unfilter(int type, const std::uint8_t* in, const std::uint8_t* up, std::uint8_t* out,
              std::size_t n) {
  switch (type) {
    case 0:
      std::memcpy(out, in, n);
      return true;
    case 1:
      for (std::size_t i = 0; i < kBpp; ++i) out[i] = in[i];
      for (std::size_t i = kBpp; i < n; ++i) out[i] = std::uint8_t(in[i] + out[i - kBpp]);
      return true;
    case 2:
      for (std::size_t i = 0; i < n; ++i) out[i] = std::uint8_t(in[i] + up[i]);
      return true;
    case 3:
      for (std::size_t i = 0; i < kBpp; ++i) out[i] = std::uint8_t(in[i] + (up[i] >> 1));
      for (std::size_t i = kBpp; i < n; ++i)
        out[i] = std::uint8_t(in[i] + ((out[i - kBpp] + up[i]) >> 1));
      return true;
    case 4:
      for (std::size_t i = 0; i < kBpp; ++i) out[i] = std::uint8_t(in[i] + up[i]);
      for (std::size_t i = kBpp; i < n; ++i)
        out[i] = std::uint8_t(in[i] + Paeth(out[i - kBpp], up[i], up[i - kBpp]));
      return true;
    default:
      return false;
  }
}

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

}  // namespace

bool DecodePngFast(const std::uint8_t* data, std::size_t size, Image* image) {
  static const std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (size < 8 || std::memcmp(data, kSignature, 8) != 0) return false;

  // The chunks, every CRC checked, up to IEND: IHDR first, the IDATs one run, no critical chunk
  // but those (a PLTE, even in an RGB file, is left to OpenCV), no transparency.
  std::uint32_t width = 0, height = 0;
  int channels = 0;
  std::vector<std::uint8_t> compressed;
  bool seen_header = false, in_idat = false, idat_done = false, seen_end = false;
  std::size_t at = 8;
  while (!seen_end) {
    if (size - at < 12) return false;
    const std::uint32_t length = BigEndian32(data + at);
    if (length > 0x7fffffffu || length > size - at - 12) return false;
    const std::uint8_t* type = data + at + 4;
    const std::uint8_t* body = data + at + 8;
    if (libdeflate_crc32(0, type, length + 4) != BigEndian32(body + length)) return false;
    at += 12 + std::size_t(length);

    if (!seen_header) {
      if (!IsType(type, "IHDR") || length != 13) return false;
      width = BigEndian32(body);
      height = BigEndian32(body + 4);
      const int depth = body[8], colour = body[9];
      if (width == 0 || height == 0 || width > kMaxSide || height > kMaxSide) return false;
      if (depth != 8 || body[10] != 0 || body[11] != 0 || body[12] != 0) return false;
      if (colour == 0)
        channels = 1;
      else if (colour == 2)
        channels = 3;
      else
        return false;  // palette, alpha: OpenCV's
      if (std::size_t(width) * height * 3 > kMaxBytes) return false;
      seen_header = true;
      continue;
    }
    if (IsType(type, "IDAT")) {
      if (idat_done) return false;  // IDATs must follow one another
      in_idat = true;
      compressed.insert(compressed.end(), body, body + length);
      continue;
    }
    if (in_idat) idat_done = true;
    if (IsType(type, "IEND"))
      seen_end = true;
    else if (!Ignorable(type))
      return false;
  }
  if (compressed.empty()) return false;

  // The zlib stream must fill the image's rows exactly and end where the IDATs end.
  const std::size_t row_bytes = std::size_t(width) * std::size_t(channels);
  const std::size_t raw_bytes = std::size_t(height) * (row_bytes + 1);
  // Deflate expands by at most 1032:1: a stream too short for the rows is refused before the
  // rows are allocated (a few bytes claiming a gigapixel).
  if (raw_bytes / 1032 > compressed.size() + 64) return false;
  std::unique_ptr<std::uint8_t[]> raw(new std::uint8_t[raw_bytes]);
  std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> inflater(
      libdeflate_alloc_decompressor());
  if (!inflater) return false;
  std::size_t in_used = 0, out_made = 0;
  if (libdeflate_zlib_decompress_ex(inflater.get(), compressed.data(), compressed.size(), raw.get(),
                                    raw_bytes, &in_used, &out_made) != LIBDEFLATE_SUCCESS ||
      in_used != compressed.size() || out_made != raw_bytes)
    return false;

  image->width = int(width);
  image->height = int(height);
  image->rgb.resize(std::size_t(width) * height * 3);
  if (channels == 3) {
    // Unfiltered straight into the image: each row's "up" is the row above, already done.
    const std::vector<std::uint8_t> zeros(row_bytes, 0);
    for (std::size_t v = 0; v < height; ++v) {
      const std::uint8_t* in = raw.get() + v * (row_bytes + 1);
      std::uint8_t* out = image->rgb.data() + v * row_bytes;
      const std::uint8_t* up = v > 0 ? out - row_bytes : zeros.data();
      if (!Unfilter<3>(in[0], in + 1, up, out, row_bytes)) return false;
    }
  } else {
    std::vector<std::uint8_t> rows(2 * row_bytes, 0);  // this row and the one above
    for (std::size_t v = 0; v < height; ++v) {
      const std::uint8_t* in = raw.get() + v * (row_bytes + 1);
      std::uint8_t* out = rows.data() + (v % 2) * row_bytes;
      const std::uint8_t* up = rows.data() + ((v + 1) % 2) * row_bytes;
      if (!Unfilter<1>(in[0], in + 1, up, out, row_bytes)) return false;
      std::uint8_t* rgb = image->rgb.data() + v * row_bytes * 3;
      for (std::size_t u = 0; u < row_bytes; ++u)
        rgb[3 * u] = rgb[3 * u + 1] = rgb[3 * u + 2] = out[u];
    }
  }
  return true;
}

}  // namespace optikin::io

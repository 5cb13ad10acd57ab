// The fast PNG decoder (src/io/png.cc): the same image as OpenCV's, byte for byte, for every PNG
// it takes; everything else left to OpenCV. The files are written here, chunk by chunk, so that
// each row filter, each chunk layout and each kind of damage is tested on purpose.
#include "optikin/io/png.h"

#include <gtest/gtest.h>
#include <libdeflate.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "optikin/core/error.h"
#include "optikin/io/log.h"

namespace optikin::io {
namespace {

using Bytes = std::vector<std::uint8_t>;

void Put32(std::uint32_t x, Bytes* b) {
  for (int s = 24; s >= 0; s -= 8) b->push_back(std::uint8_t(x >> s));
}

void PutChunk(const char* type, const Bytes& body, Bytes* png) {
  Put32(std::uint32_t(body.size()), png);
  Bytes typed(type, type + 4);
  typed.insert(typed.end(), body.begin(), body.end());
  png->insert(png->end(), typed.begin(), typed.end());
  Put32(std::uint32_t(libdeflate_crc32(0, typed.data(), typed.size())), png);
}

Bytes Header(int width, int height, int depth, int colour, int interlace = 0) {
  Bytes h;
  Put32(std::uint32_t(width), &h);
  Put32(std::uint32_t(height), &h);
  h.insert(h.end(), {std::uint8_t(depth), std::uint8_t(colour), 0, 0, std::uint8_t(interlace)});
  return h;
}

Bytes Zlib(const Bytes& raw, int level = 6) {
  libdeflate_compressor* c = libdeflate_alloc_compressor(level);
  Bytes out(libdeflate_zlib_compress_bound(c, raw.size()));
  out.resize(libdeflate_zlib_compress(c, raw.data(), raw.size(), out.data(), out.size()));
  libdeflate_free_compressor(c);
  return out;
}

int PaethPredictor(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// The filtered scanlines of an 8-bit image with `bpp` bytes per pixel, row v with filter
// filters[v % filters.size()] (PNG specification, section 9, in the encoder's direction).
Bytes Filtered(const Bytes& pixels, int width, int height, int bpp,
               const std::vector<int>& filters) {
  const std::size_t n = std::size_t(width) * bpp;
  Bytes out;
  for (int v = 0; v < height; ++v) {
    const int f = filters[std::size_t(v) % filters.size()];
    out.push_back(std::uint8_t(f));
    const std::uint8_t* row = &pixels[std::size_t(v) * n];
    for (std::size_t i = 0; i < n; ++i) {
      const int a = i >= std::size_t(bpp) ? row[i - bpp] : 0;
      const int b = v > 0 ? row[i - n] : 0;
      const int c = v > 0 && i >= std::size_t(bpp) ? row[i - n - bpp] : 0;
      const int pred = f == 0   ? 0
                       : f == 1 ? a
                       : f == 2 ? b
                       : f == 3 ? (a + b) / 2
                                : PaethPredictor(a, b, c);
      out.push_back(std::uint8_t(row[i] - pred));
    }
  }
  return out;
}

// Noise over gradients, as a camera frame looks to the filters: every predictor gets used.
Bytes Pixels(int width, int height, int bpp, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-20, 20);
  Bytes p(std::size_t(width) * height * bpp);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u)
      for (int k = 0; k < bpp; ++k) {
        const int base = (u * 7 + v * 3 + k * 60) % 256;
        p[(std::size_t(v) * width + u) * bpp + k] =
            std::uint8_t(std::clamp(base + noise(rng), 0, 255));
      }
  return p;
}

struct PngSpec {
  int width = 37, height = 23, colour = 2;  // 2 RGB, 0 grey
  std::vector<int> filters = {0, 1, 2, 3, 4};
  int idat_chunks = 1;
  std::vector<std::pair<std::string, Bytes>> before_idat, after_idat;
  bool end = true;
};

Bytes Png(const PngSpec& s, unsigned seed = 1) {
  const int bpp = s.colour == 2 ? 3 : 1;
  const Bytes z =
      Zlib(Filtered(Pixels(s.width, s.height, bpp, seed), s.width, s.height, bpp, s.filters));
  Bytes png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  PutChunk("IHDR", Header(s.width, s.height, 8, s.colour), &png);
  for (const auto& [type, body] : s.before_idat) PutChunk(type.c_str(), body, &png);
  const std::size_t step = (z.size() + std::size_t(s.idat_chunks) - 1) / std::size_t(s.idat_chunks);
  for (std::size_t at = 0; at < z.size(); at += step)
    PutChunk("IDAT", Bytes(z.begin() + long(at), z.begin() + long(std::min(z.size(), at + step))),
             &png);
  for (const auto& [type, body] : s.after_idat) PutChunk(type.c_str(), body, &png);
  if (s.end) PutChunk("IEND", {}, &png);
  return png;
}

// OpenCV's reading, as optikin's: IMREAD_COLOR, then to RGB. Empty when OpenCV refuses.
Image ThroughOpenCv(const Bytes& png) {
  Image im;
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(png, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    return im;
  }
  if (bgr.empty()) return im;
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  im.width = rgb.cols;
  im.height = rgb.rows;
  im.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
  return im;
}

void ExpectSameAsOpenCv(const Bytes& png) {
  Image fast;
  ASSERT_TRUE(DecodePngFast(png.data(), png.size(), &fast));
  const Image slow = ThroughOpenCv(png);
  ASSERT_GT(slow.width, 0) << "OpenCV refuses what the fast decoder read";
  EXPECT_EQ(fast.width, slow.width);
  EXPECT_EQ(fast.height, slow.height);
  EXPECT_TRUE(fast.rgb == slow.rgb);
}

TEST(Png, EveryRowFilterDecodesAsOpenCvDoes) {
  for (int f = 0; f <= 4; ++f) {
    SCOPED_TRACE("filter " + std::to_string(f));
    PngSpec s;
    s.filters = {f};
    ExpectSameAsOpenCv(Png(s, unsigned(f)));
  }
  PngSpec mixed;  // a different filter on each row: "up" is always the row above, unfiltered
  mixed.filters = {4, 3, 1, 2, 0, 4, 4, 3, 3};
  ExpectSameAsOpenCv(Png(mixed, 9));
}

TEST(Png, GreyIsReplicatedToTheThreeChannelsAsOpenCvDoes) {
  PngSpec s;
  s.colour = 0;
  ExpectSameAsOpenCv(Png(s, 3));
  s.width = 1;  // one pixel wide: every filter's left neighbour is outside the row
  s.height = 5;
  ExpectSameAsOpenCv(Png(s, 4));
}

TEST(Png, SplitDataAndAncillaryChunksDecodeAsOpenCvDoes) {
  PngSpec s;
  s.idat_chunks = 7;
  s.before_idat = {{"gAMA", {0, 0, 0xb1, 0x8f}}, {"tEXt", {'a', 0, 'b'}}};
  s.after_idat = {{"tIME", {0x07, 0xea, 12, 14, 9, 0, 0}}};
  ExpectSameAsOpenCv(Png(s, 5));
}

TEST(Png, WhatOpenCvWritesDecodesAsOpenCvDoes) {
  const Bytes pixels = Pixels(64, 48, 3, 6);
  const cv::Mat rgb(48, 64, CV_8UC3, const_cast<std::uint8_t*>(pixels.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  for (int level : {0, 1, 6, 9})
    for (int strategy : {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED,
                         cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY, cv::IMWRITE_PNG_STRATEGY_RLE}) {
      SCOPED_TRACE("level " + std::to_string(level) + " strategy " + std::to_string(strategy));
      Bytes png;
      ASSERT_TRUE(
          cv::imencode(".png", bgr, png,
                       {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy}));
      ExpectSameAsOpenCv(png);
    }
  // A black frame at the strongest compression (~1000:1, near deflate's limit): still read.
  Bytes black;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(1024, 1280, CV_8UC3, cv::Scalar(0, 0, 0)), black,
                           {cv::IMWRITE_PNG_COMPRESSION, 9}));
  ExpectSameAsOpenCv(black);
  std::printf("black 1280 x 1024 frame: %zu bytes of PNG\n", black.size());
}

TEST(Png, WhatItDoesNotReadIsLeftToOpenCv) {
  Image im;
  auto refused = [&](const Bytes& png) { return !DecodePngFast(png.data(), png.size(), &im); };
  // Pixel formats: 16-bit, RGBA, palette, interlaced.
  const cv::Mat rgb16(8, 8, CV_16UC3, cv::Scalar(1000, 2000, 3000));
  const cv::Mat rgba(8, 8, CV_8UC4, cv::Scalar(10, 20, 30, 40));
  Bytes png;
  ASSERT_TRUE(cv::imencode(".png", rgb16, png));
  EXPECT_TRUE(refused(png));
  ASSERT_TRUE(cv::imencode(".png", rgba, png));
  EXPECT_TRUE(refused(png));
  for (const Bytes& header :
       {Header(8, 8, 8, 3), Header(8, 8, 8, 2, 1), Header(8, 8, 16, 0), Header(0, 8, 8, 2)}) {
    Bytes p = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    PutChunk("IHDR", header, &p);
    PutChunk("IDAT", Zlib(Bytes(8 * 25, 0)), &p);
    PutChunk("IEND", {}, &p);
    EXPECT_TRUE(refused(p));
  }
  // Transparency and critical chunks other than IHDR, IDAT, IEND.
  PngSpec s;
  s.before_idat = {{"tRNS", {0, 1, 0, 2, 0, 3}}};
  EXPECT_TRUE(refused(Png(s)));
  s.before_idat = {{"PLTE", {1, 2, 3}}};
  EXPECT_TRUE(refused(Png(s)));
  s.before_idat = {{"ZZZZ", {1}}};
  EXPECT_TRUE(refused(Png(s)));
  // IDATs that do not follow one another; no IEND.
  s.before_idat.clear();
  s.idat_chunks = 3;
  EXPECT_FALSE(refused(Png(s)));
  {  // a tEXt between two halves of the data
    const Bytes z = Zlib(Filtered(Pixels(37, 23, 3, 1), 37, 23, 3, s.filters));
    Bytes p = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    PutChunk("IHDR", Header(37, 23, 8, 2), &p);
    PutChunk("IDAT", Bytes(z.begin(), z.begin() + long(z.size() / 2)), &p);
    PutChunk("tEXt", {'a', 0, 'b'}, &p);
    PutChunk("IDAT", Bytes(z.begin() + long(z.size() / 2), z.end()), &p);
    PutChunk("IEND", {}, &p);
    EXPECT_TRUE(refused(p));
  }
  s.end = false;
  EXPECT_TRUE(refused(Png(s)));
  EXPECT_TRUE(refused(Bytes{'n', 'o', 't', ' ', 'a', ' ', 'p', 'n', 'g'}));
}

TEST(Png, ImageDataOfTheWrongAmountOrFilterIsLeftToOpenCv) {
  Image im;
  const int w = 16, h = 8;
  const Bytes rows = Filtered(Pixels(w, h, 3, 2), w, h, 3, {1, 2, 3});
  auto file = [&](const Bytes& zlib) {
    Bytes p = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    PutChunk("IHDR", Header(w, h, 8, 2), &p);
    PutChunk("IDAT", zlib, &p);
    PutChunk("IEND", {}, &p);
    return p;
  };
  const Bytes good = file(Zlib(rows));
  EXPECT_TRUE(DecodePngFast(good.data(), good.size(), &im));
  Bytes short_rows(rows.begin(), rows.end() - 1), long_rows = rows, bad_filter = rows;
  long_rows.push_back(0);
  bad_filter[std::size_t(3 * w + 1) * 2] = 5;  // the third row's filter byte: no filter 5
  Bytes trailing = Zlib(rows);
  trailing.push_back(0);  // bytes after the zlib stream's end
  Bytes bad_checksum = Zlib(rows);
  bad_checksum.back() ^= 1;  // the stream's Adler-32
  for (const Bytes& p : {file(Zlib(short_rows)), file(Zlib(long_rows)), file(Zlib(bad_filter)),
                         file(trailing), file(bad_checksum)})
    EXPECT_FALSE(DecodePngFast(p.data(), p.size(), &im));
}

TEST(Png, DamagedFilesAreLeftToOpenCvOrReadAsItReadsThem) {
  // Every cut and every byte of a small file changed: the fast decoder either refuses (OpenCV
  // then judges the file) or returns exactly what OpenCV returns. Nothing crashes.
  PngSpec s;
  s.width = 9;
  s.height = 6;
  s.idat_chunks = 2;
  s.before_idat = {{"tEXt", {'k', 0, 'v'}}};
  const Bytes png = Png(s, 8);
  Image im;
  for (std::size_t n = 0; n < png.size(); ++n)
    EXPECT_FALSE(DecodePngFast(png.data(), n, &im)) << "cut at " << n;
  std::mt19937 rng(11);
  int read = 0;
  for (std::size_t i = 0; i < png.size(); ++i) {
    Bytes damaged = png;
    damaged[i] = std::uint8_t(damaged[i] ^ (1 + rng() % 255));
    if (!DecodePngFast(damaged.data(), damaged.size(), &im)) continue;
    ++read;
    const Image slow = ThroughOpenCv(damaged);
    EXPECT_TRUE(slow.width == im.width && slow.height == im.height && slow.rgb == im.rgb)
        << "byte " << i;
  }
  // The CRCs catch every change inside a chunk; what is left is a change that means nothing
  // (none here: the signature and every chunk are checked).
  EXPECT_EQ(read, 0);
}

// ReadImage(path) throws an IoError whose message contains `what`.
void ExpectReadError(const std::string& path, const std::string& what) {
  try {
    ReadImage(path);
    ADD_FAILURE() << path << " read";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(Png, ReadImageGivesTheSameImageThroughEitherDecoder) {
  const std::string dir = ::testing::TempDir() + "/optikin_png_test";
  std::filesystem::create_directories(dir);
  Image im;
  im.width = 50;
  im.height = 30;
  im.rgb = Pixels(50, 30, 3, 12);
  WriteImage(dir + "/a.png", im);  // a fast-decoder PNG
  WriteImage(dir + "/a.jpg", im);  // OpenCV's
  const Image png = ReadImage(dir + "/a.png");
  EXPECT_EQ(png.width, 50);
  EXPECT_TRUE(png.rgb == im.rgb);
  EXPECT_EQ(ReadImage(dir + "/a.jpg").width, 50);
  // A 16-bit PNG is OpenCV's: it reads, scaled to 8 bits.
  const cv::Mat rgb16(4, 6, CV_16UC3, cv::Scalar(256 * 10, 256 * 20, 256 * 30));
  ASSERT_TRUE(cv::imwrite(dir + "/b.png", rgb16));
  const Image b = ReadImage(dir + "/b.png");
  ASSERT_EQ(b.width, 6);
  EXPECT_EQ(b.rgb[0], 30);  // (B, G, R) = (10, 20, 30) in OpenCV's order
  // A damaged PNG: refused by both, named.
  Bytes cut = Png(PngSpec{}, 2);
  cut.resize(cut.size() / 2);
  {
    FILE* f = std::fopen((dir + "/c.png").c_str(), "wb");
    std::fwrite(cut.data(), 1, cut.size(), f);
    std::fclose(f);
  }
  ExpectReadError(dir + "/c.png", "c.png: cannot read the image");
  ExpectReadError(dir, "not an image file (a directory?)");
  // A file far too large for an image (sparse: no disk used) is refused before it is read.
  {
    std::FILE* f = std::fopen((dir + "/huge.png").c_str(), "wb");
    std::fclose(f);
  }
  std::filesystem::resize_file(dir + "/huge.png", (std::uintmax_t(1) << 30) + 1);
  ExpectReadError(dir + "/huge.png", "too large for an image file");
  std::filesystem::remove(dir + "/huge.png");
}

}  // namespace
}  // namespace optikin::io

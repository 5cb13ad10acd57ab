#include "codecs.h"

#include <bzlib.h>
#include <lz4frame.h>
#include <zstd.h>

#include <cstring>

namespace optikin::bag {

bool Decompress(const std::string& codec, const std::uint8_t* src, std::size_t n,
                std::uint64_t size, std::vector<std::uint8_t>* out, std::string* why) {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (size > kMaxChunkBytes) return fail("an uncompressed size of " + std::to_string(size));
  const bool plain = codec.empty() || codec == "none";
  if (plain && n != size) return fail("uncompressed, but its sizes differ");
  // No codec expands data more than ~1000 times: a larger claim is damage, not allocated.
  if (size > 1024 * (std::uint64_t(n) + 64))
    return fail("an uncompressed size its data cannot hold");
  if (codec == "zstd") {
    const unsigned long long claimed = ZSTD_getFrameContentSize(src, n);
    if (claimed != ZSTD_CONTENTSIZE_UNKNOWN && claimed != size)
      return fail("zstd: a frame of another size than said");
  }
  out->resize(std::size_t(size));
  if (plain) {
    if (n > 0) std::memcpy(out->data(), src, n);
    return true;
  }
  if (codec == "zstd") {
    const std::size_t k = ZSTD_decompress(out->data(), out->size(), src, n);
    if (ZSTD_isError(k)) return fail(std::string("zstd: ") + ZSTD_getErrorName(k));
    if (k != size) return fail("zstd: a size other than said");
    return true;
  }
  if (codec == "lz4") {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)))
      return fail("lz4: no context");
    std::size_t in_at = 0, out_at = 0, status = 1;
    while (status != 0 && in_at < n) {
      std::size_t in_n = n - in_at, out_n = out->size() - out_at;
      status = LZ4F_decompress(ctx, out->data() + out_at, &out_n, src + in_at, &in_n, nullptr);
      if (LZ4F_isError(status)) break;
      in_at += in_n;
      out_at += out_n;
      if (in_n == 0 && out_n == 0) break;
    }
    LZ4F_freeDecompressionContext(ctx);
    if (LZ4F_isError(status)) return fail(std::string("lz4: ") + LZ4F_getErrorName(status));
    if (status != 0 || out_at != size) return fail("lz4: a stream cut short or of another size");
    return true;
  }
  if (codec == "bz2") {
    unsigned int got = unsigned(size);
    const int rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out->data()), &got,
                                              const_cast<char*>(reinterpret_cast<const char*>(src)),
                                              unsigned(n), 0, 0);
    if (rc != BZ_OK) return fail("bz2: error " + std::to_string(rc));
    if (got != size) return fail("bz2: a size other than said");
    return true;
  }
  return fail("compression '" + codec + "' (expected zstd, lz4, bz2 or none)");
}

}  // namespace optikin::bag

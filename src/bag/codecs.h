// The decompressors the bag readers share: zstd and lz4 (frame format) for MCAP chunks and
// rosbag2 messages, lz4 (ROS 1's lz4 is the standard frame format) and bz2 for ROS 1 chunks.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace optikin::bag {

// Decompresses `n` bytes into exactly `size` bytes of `out`. False (with `why`) when the data
// do not decompress, or not to that size. `codec`: "zstd", "lz4", "bz2", or "" / "none".
bool Decompress(const std::string& codec, const std::uint8_t* data, std::size_t n,
                std::uint64_t size, std::vector<std::uint8_t>* out, std::string* why);

// A size no chunk of a bag reaches (512 MiB): a larger one read from a file is damage.
constexpr std::uint64_t kMaxChunkBytes = std::uint64_t(1) << 29;

}  // namespace optikin::bag

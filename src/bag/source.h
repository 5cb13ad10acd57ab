// A bag file's bytes read at offsets: a file (pread, safe from several threads at once) or a
// buffer in memory (the fuzz targets'). Shared by the MCAP and ROS 1 readers.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "optikin/bag/bag.h"

namespace optikin::bag {

class Source {
 public:
  virtual ~Source() = default;
  virtual std::uint64_t size() const = 0;
  // Reads exactly n bytes at `offset`; false when the file has fewer.
  virtual bool ReadAt(std::uint64_t offset, std::size_t n, std::uint8_t* out) const = 0;
};

// Throws IoError naming the file when it cannot be opened or is not a regular file.
class FileSource : public Source {
 public:
  explicit FileSource(const std::string& path);
  ~FileSource() override;
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;
  std::uint64_t size() const override { return size_; }
  bool ReadAt(std::uint64_t offset, std::size_t n, std::uint8_t* out) const override;

 private:
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

class MemorySource : public Source {
 public:
  explicit MemorySource(std::vector<std::uint8_t> b) : b_(std::move(b)) {}
  std::uint64_t size() const override { return b_.size(); }
  bool ReadAt(std::uint64_t offset, std::size_t n, std::uint8_t* out) const override;

 private:
  std::vector<std::uint8_t> b_;
};

// The last few chunks decompressed, most recent first. Two decoding threads read frames one after
// the other and, at a chunk's end, from two chunks at once: with one chunk kept, each would
// evict the other's and decompress it again. Not thread-safe: the reader's lock guards it.
class ChunkCache {
 public:
  using Chunk = std::shared_ptr<const std::vector<std::uint8_t>>;
  Chunk Get(std::uint64_t key) {
    for (std::size_t k = 0; k < entries_.size(); ++k)
      if (entries_[k].first == key) {
        std::pair<std::uint64_t, Chunk> hit = std::move(entries_[k]);
        entries_.erase(entries_.begin() + long(k));
        entries_.insert(entries_.begin(), std::move(hit));
        return entries_.front().second;
      }
    return nullptr;
  }
  void Put(std::uint64_t key, Chunk chunk) {
    entries_.insert(entries_.begin(), {key, std::move(chunk)});
    if (entries_.size() > kEntries) {
      // An evicted chunk no message holds any more lends its memory to the next one: a fresh
      // megabyte buffer per chunk costs its page faults (~5% of replay's rate).
      if (entries_.back().second.use_count() == 1)
        spare_ =
            std::move(*std::const_pointer_cast<std::vector<std::uint8_t>>(entries_.back().second));
      entries_.pop_back();
    }
  }
  // A buffer to decompress the next chunk into (empty, or an evicted chunk's).
  std::vector<std::uint8_t> TakeSpare() { return std::move(spare_); }

 private:
  static constexpr std::size_t kEntries = 3;
  std::vector<std::pair<std::uint64_t, Chunk>> entries_;
  std::vector<std::uint8_t> spare_;
};

// The message at ref.b, ref.c bytes long, in a decompressed chunk (ref.a - 1 its record's byte),
// as a view the chunk is kept alive for. Throws InputError naming `path` when it is not inside.
Bytes MessageInChunk(const ChunkCache::Chunk& chunk, const MessageRef& ref,
                     const std::string& path);

}  // namespace optikin::bag

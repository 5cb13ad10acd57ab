// A bag file's bytes read at offsets: a file (pread, safe from several threads at once) or a
// buffer in memory (the fuzz targets'). Shared by the MCAP and ROS 1 readers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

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

}  // namespace optikin::bag

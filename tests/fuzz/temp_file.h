// The fuzz input written to a file of its own (for readers that open files: rosbag, sqlite).
#pragma once

#include <unistd.h>

#include <cstdio>
#include <string>

namespace optikin::fuzz {

class TempFile {
 public:
  TempFile(const std::uint8_t* data, std::size_t size, const char* suffix) {
    path_ = "/tmp/optikin_fuzz_" + std::to_string(::getpid()) + suffix;
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f) Fail("cannot write", path_);
    if (size > 0) std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace optikin::fuzz

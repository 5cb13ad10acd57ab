// Little-endian reading with bounds checks, for the bag readers. A read past the end throws
// Truncated, which each reader turns into an InputError (or a warning) naming its file and record.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace optikin::bag {

// A ROS time (seconds and nanoseconds) in nanoseconds.
inline std::int64_t StampNs(std::int64_t sec, std::uint32_t nsec) {
  return sec * 1000000000 + std::int64_t(nsec);
}

struct Truncated : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Cursor {
 public:
  Cursor(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  std::size_t at() const { return at_; }
  std::size_t left() const { return n_ - at_; }
  const std::uint8_t* here() const { return p_ + at_; }
  void Skip(std::size_t k) {
    Need(k);
    at_ += k;
  }
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, p_ + at_, sizeof(T));  // little-endian hosts only (x86, ARM)
    at_ += sizeof(T);
    return v;
  }
  std::uint8_t U8() { return Get<std::uint8_t>(); }
  std::uint16_t U16() { return Get<std::uint16_t>(); }
  std::uint32_t U32() { return Get<std::uint32_t>(); }
  std::uint64_t U64() { return Get<std::uint64_t>(); }
  // A string or byte run whose length comes first (u32).
  std::string String32() {
    const std::uint32_t k = U32();
    Need(k);
    std::string s(reinterpret_cast<const char*>(p_ + at_), k);
    at_ += k;
    return s;
  }
  void Need(std::size_t k) const {
    if (k > n_ - at_)
      throw Truncated("needs " + std::to_string(k) + " bytes at byte " + std::to_string(at_) +
                      ", " + std::to_string(n_ - at_) + " left");
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t at_ = 0;
};

}  // namespace optikin::bag

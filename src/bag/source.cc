#include "source.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "optikin/core/error.h"

namespace optikin::bag {

FileSource::FileSource(const std::string& path) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw IoError(path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    throw IoError(path + ": not a regular file");
  }
  size_ = std::uint64_t(st.st_size);
}

FileSource::~FileSource() { ::close(fd_); }

bool FileSource::ReadAt(std::uint64_t offset, std::size_t n, std::uint8_t* out) const {
  if (offset > size_ || n > size_ - offset) return false;
  std::size_t done = 0;
  while (done < n) {
    const ssize_t k = ::pread(fd_, out + done, n - done, off_t(offset + done));
    if (k <= 0) {
      if (k < 0 && errno == EINTR) continue;
      return false;
    }
    done += std::size_t(k);
  }
  return true;
}

bool MemorySource::ReadAt(std::uint64_t offset, std::size_t n, std::uint8_t* out) const {
  if (offset > b_.size() || n > b_.size() - offset) return false;
  if (n > 0) std::memcpy(out, b_.data() + offset, n);
  return true;
}

Bytes MessageInChunk(const ChunkCache::Chunk& chunk, const MessageRef& ref,
                     const std::string& path) {
  if (ref.b > chunk->size() || ref.c > chunk->size() - ref.b)
    throw InputError(path, "chunk at byte " + std::to_string(ref.a - 1),
                     "a message inside the chunk");
  Bytes out;
  out.owner = chunk;  // the chunk lives while the message is used, whatever is read next
  out.data = chunk->data() + ref.b;
  out.size = std::size_t(ref.c);
  return out;
}

}  // namespace optikin::bag

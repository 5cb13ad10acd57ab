// Logs as rovers record them: ROS 1 bags (.bag), ROS 2 bags in MCAP (.mcap) and rosbag2's sqlite3
// storage (a folder with metadata.yaml and .db3 files, or one .db3), read directly
// (docs/log-format.md, "Bags").
//
// A Bag lists its topics and streams its messages in the order they were recorded, one at a
// time: memory stays flat whatever the bag's size. Each message keeps a small reference by which
// it is read again later (a frame's image, decoded when the frame is measured). What a damaged bag
// let pass (a chunk that does not decompress or fails its CRC, a file cut short) is skipped and
// named in `warnings()`; the messages before and after it are kept.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "optikin/core/types.h"

namespace optikin::bag {

// How a message's bytes are serialised.
enum class Serialization { kRos1, kCdr };

struct Topic {
  std::string name;
  std::string type;  // as the bag names it: "sensor_msgs/Image" or "sensor_msgs/msg/Image"
  Serialization serialization = Serialization::kCdr;
  std::uint64_t count = 0;  // messages the bag holds on it (as far as it could be read)
  TimestampNs first_ns = 0, last_ns = 0;  // their receive times
  // Counts one more message, received at `t`.
  void Count(TimestampNs t) {
    if (count == 0 || t < first_ns) first_ns = t;
    if (count == 0 || t > last_ns) last_ns = t;
    ++count;
  }
};

// Where a message lies, for reading it again (opaque to users of Bag).
struct MessageRef {
  std::uint64_t a = 0, b = 0, c = 0;
};

// A message's bytes read again: a view into a buffer `owner` keeps alive (a decompressed chunk
// that other reads share, or the message's own copy), so a frame's megabytes are not copied.
struct Bytes {
  std::shared_ptr<const std::vector<std::uint8_t>> owner;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::vector<std::uint8_t> Copy() const { return {data, data + size}; }
  // The whole of a buffer of its own.
  static Bytes Own(std::vector<std::uint8_t> b) {
    Bytes r;
    auto p = std::make_shared<const std::vector<std::uint8_t>>(std::move(b));
    r.data = p->data();
    r.size = p->size();
    r.owner = std::move(p);
    return r;
  }
};

struct Message {
  std::size_t topic = 0;       // index into Topics()
  TimestampNs receive_ns = 0;  // the recorder's time (ROS 1 bag time, MCAP log_time, rosbag2's)
  MessageRef ref;
  const std::uint8_t* data = nullptr;  // valid during the callback only
  std::size_t size = 0;
};

class Bag {
 public:
  virtual ~Bag() = default;
  const std::string& path() const { return path_; }
  // "ROS 1 bag", "MCAP", "rosbag2 sqlite3".
  virtual std::string Format() const = 0;
  // Every topic with its type and how many messages it holds.
  virtual const std::vector<Topic>& Topics() = 0;
  // Calls `f` for every message on the topics whose indices are in `topics` (all when empty), in
  // the order of the bag's receive times.
  virtual void Scan(const std::vector<std::size_t>& topics,
                    const std::function<void(const Message&)>& f) = 0;
  // A message's bytes, from the reference Scan gave. Safe to call from several threads.
  virtual Bytes Read(const MessageRef& ref) const = 0;
  // What was skipped, one line each.
  const std::vector<std::string>& warnings() const { return warnings_; }

 protected:
  explicit Bag(std::string path) : path_(std::move(path)) {}
  // Adds a warning, once however often the same thing is found.
  void Warn(const std::string& w);
  std::string path_;
  std::vector<std::string> warnings_;
};

// True when `path` is a bag OpenBag reads: a file ending in .bag, .mcap or .db3, or a folder with
// a rosbag2 metadata.yaml. (A log folder in optikin's own layout is not.)
bool IsBag(const std::string& path);

// Opens a bag by its name and content. Throws IoError for a file that cannot be read, InputError
// (naming the file and what was expected) for one that is not a bag of its kind.
std::unique_ptr<Bag> OpenBag(const std::string& path);

// The readers behind OpenBag, by format. The MCAP reader reads a file or bytes in memory.
std::unique_ptr<Bag> OpenMcap(const std::string& path);
std::unique_ptr<Bag> OpenMcapBytes(std::vector<std::uint8_t> bytes, const std::string& name);
std::unique_ptr<Bag> OpenRos1Bag(const std::string& path);
std::unique_ptr<Bag> OpenRosbag2Sqlite(const std::string& path);

}  // namespace optikin::bag

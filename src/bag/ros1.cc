// The ROS 1 bag reader (format 2.0, as rosbag writes it): records of a header (fields
// `name=value`, each length-prefixed) and data; chunks of records compressed with lz4 (the
// standard LZ4 frame format), bz2 or not; connections naming each topic and type. Debian's
// rosbag_storage is not used to read the container: it overflows a heap buffer on a damaged
// record header (ros::Header::parse, found by the ros1 fuzz target) and refuses a bag cut short
// (its index, at the end, is lost). This reader checks every length against what is there, keeps
// what comes before any damage, and reads the counts from the index when it is whole. CameraInfo
// and JointState are decoded with Debian's roscpp_serialization and sensor_msgs, images in place
// (messages.cc).

#include <algorithm>
#include <cstring>
#include <map>
#include <mutex>

#include "bytes.h"
#include "codecs.h"
#include "optikin/bag/bag.h"
#include "optikin/core/error.h"
#include "source.h"

namespace optikin::bag {
// (A named namespace: the bag readers share a unity build.)
namespace ros1_reader {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr std::size_t kMagicSize = 13;
enum Op : std::uint8_t {
  kMessageData = 0x02,
  kBagHeader = 0x03,
  kIndexData = 0x04,
  kChunk = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07,
};

// A record's header fields.
using Fields = std::map<std::string, std::string>;

bool ParseFields(const std::uint8_t* p, std::size_t n, Fields* out) {
  out->clear();
  try {
    Cursor c(p, n);
    while (c.left() > 0) {
      const std::string field = c.String32();
      const std::size_t eq = field.find('=');
      if (eq == std::string::npos) return false;
      (*out)[field.substr(0, eq)] = field.substr(eq + 1);
    }
    return true;
  } catch (const Truncated&) {
    return false;
  }
}

template <typename T>
bool Field(const Fields& f, const char* name, T* v) {
  const auto it = f.find(name);
  if (it == f.end() || it->second.size() != sizeof(T)) return false;
  std::memcpy(v, it->second.data(), sizeof(T));
  return true;
}

TimestampNs Time(const Fields& f, const char* name) {
  std::uint64_t t = 0;
  if (!Field(f, name, &t)) return -1;
  const std::uint32_t sec = std::uint32_t(t & 0xffffffffu), nsec = std::uint32_t(t >> 32);
  return StampNs(sec, nsec);
}

// One record in a buffer: where its header and data lie.
struct Record {
  std::size_t header_at = 0, header_len = 0, data_at = 0, data_len = 0;
};

// The record at `at` in `b`; false when it does not fit.
bool RecordAt(const std::uint8_t* b, std::size_t n, std::size_t at, Record* r) {
  if (at > n || n - at < 4) return false;
  std::uint32_t hl;
  std::memcpy(&hl, b + at, 4);
  if (hl > n - at - 4 || n - at - 4 - hl < 4) return false;
  std::uint32_t dl;
  std::memcpy(&dl, b + at + 4 + hl, 4);
  if (dl > n - at - 8 - hl) return false;
  *r = {at + 4, hl, at + 8 + hl, dl};
  return true;
}

class Ros1Bag : public Bag {
 public:
  explicit Ros1Bag(const std::string& path) : Bag(path), file_(path), size_(file_.size()) {
    char magic[kMagicSize];
    if (!ReadAt(0, kMagicSize, reinterpret_cast<std::uint8_t*>(magic)) ||
        std::memcmp(magic, kMagic, kMagicSize) != 0)
      throw InputError(path, "its first line", "a ROS 1 bag (it starts with #ROSBAG V2.0)");
  }

  std::string Format() const override { return "ROS 1 bag"; }

  const std::vector<Topic>& Topics() override {
    if (!counted_) {
      if (!TopicsFromIndex()) {
        for (Topic& t : topics_) t.count = 0;
        counting_ = true;
        Scan({}, [](const Message&) {});
        counting_ = false;
      }
      counted_ = true;
    }
    return topics_;
  }

  void Scan(const std::vector<std::size_t>& which,
            const std::function<void(const Message&)>& f) override {
    std::vector<char> want;
    auto wanted = [&](std::size_t t) {
      if (which.empty()) return true;
      if (want.size() != topics_.size()) {
        want.assign(topics_.size(), 0);
        for (const std::size_t k : which)
          if (k < want.size()) want[k] = 1;
      }
      return t < want.size() && want[t] != 0;
    };
    auto on_message = [&](const Fields& h, const std::uint8_t* data, std::size_t n,
                          MessageRef ref) {
      std::uint32_t conn = 0;
      const TimestampNs t = Time(h, "time");
      if (!Field(h, "conn", &conn) || t < 0) return;
      const auto it = conn_topic_.find(conn);
      if (it == conn_topic_.end()) return;
      Topic& topic = topics_[it->second];
      if (counting_) topic.Count(t);
      if (!wanted(it->second)) return;
      Message m;
      m.topic = it->second;
      m.receive_ns = t;
      m.ref = ref;
      m.data = data;
      m.size = n;
      f(m);
    };
    std::uint64_t at = kMagicSize;
    std::vector<std::uint8_t> rec, chunk;
    Fields h;
    while (at < size_) {
      std::size_t hl = 0;
      std::uint8_t op = 0;
      std::uint64_t next = 0;
      const Got got = ReadRecord(at, &rec, &hl, &h, &op, &next);
      if (got != Got::kRecord) {
        Warn("the record at byte " + std::to_string(at) +
             (got == Got::kCutShort  ? " is cut short (the file ends inside it)"
              : got == Got::kPastEnd ? " runs past the end of the file (cut short or damaged)"
                                     : " has a damaged header") +
             ": what came before is kept");
        return;
      }
      const std::size_t dl = rec.size() - hl;
      if (op == kConnection) OnConnection(h, rec.data() + hl, dl);
      if (op == kMessageData) on_message(h, rec.data() + hl, dl, {0, at + 8 + hl, dl});
      if (op == kChunk) {
        std::string why;
        if (Unchunk(h, rec.data() + hl, dl, &chunk, &why)) {
          ScanChunk(chunk, at, on_message);
        } else {
          Warn("chunk at byte " + std::to_string(at) + ": " + why + ": its messages are skipped");
        }
      }
      at = next;
    }
  }

  Bytes Read(const MessageRef& ref) const override {
    if (ref.a == 0) {
      std::vector<std::uint8_t> out(ref.c);
      if (!ReadAt(ref.b, ref.c, out.data()))
        throw InputError(path_, "message at byte " + std::to_string(ref.b), "a readable message");
      return Bytes::Own(std::move(out));
    }
    std::lock_guard<std::mutex> lock(cache_mutex_);
    ChunkCache::Chunk chunk = cache_.Get(ref.a);
    if (!chunk) {
      const std::uint64_t at = ref.a - 1;
      std::vector<std::uint8_t>& rec = read_buffer_;  // kept from read to read (mcap.cc)
      std::vector<std::uint8_t> records = cache_.TakeSpare();
      std::size_t hl = 0;
      std::uint8_t op = 0;
      std::uint64_t next = 0;
      Fields h;
      std::string why = "a chunk that reads (it did when the bag was indexed)";
      const bool ok = ReadRecord(at, &rec, &hl, &h, &op, &next) == Got::kRecord && op == kChunk &&
                      Unchunk(h, rec.data() + hl, rec.size() - hl, &records, &why);
      if (!ok) throw InputError(path_, "chunk at byte " + std::to_string(at), why);
      chunk = std::make_shared<const std::vector<std::uint8_t>>(std::move(records));
      cache_.Put(ref.a, chunk);
    }
    return MessageInChunk(chunk, ref, path_);
  }

 private:
  bool ReadAt(std::uint64_t offset, std::size_t n, std::uint8_t* out) const {
    return file_.ReadAt(offset, n, out);
  }

  enum class Got { kRecord, kCutShort, kPastEnd, kDamagedHeader };
  // The record at byte `at` of the file: its header and data in `rec` (the header its first
  // `header_len` bytes), the header's fields in `h` and its op in `op`, `next` the byte after it.
  Got ReadRecord(std::uint64_t at, std::vector<std::uint8_t>* rec, std::size_t* header_len,
                 Fields* h, std::uint8_t* op, std::uint64_t* next) const {
    std::uint8_t len[4];
    std::uint32_t hl, dl;
    if (!ReadAt(at, 4, len)) return Got::kCutShort;
    std::memcpy(&hl, len, 4);
    if (hl > size_ - at - 4 || !ReadAt(at + 4 + hl, 4, len)) return Got::kCutShort;
    std::memcpy(&dl, len, 4);
    if (dl > size_ - at - 8 - hl || hl + std::uint64_t(dl) > kMaxChunkBytes) return Got::kPastEnd;
    rec->resize(std::size_t(hl) + dl);
    if (!ReadAt(at + 4, hl, rec->data()) || !ReadAt(at + 8 + hl, dl, rec->data() + hl))
      return Got::kCutShort;
    *header_len = hl;
    *next = at + 8 + hl + dl;
    if (!ParseFields(rec->data(), hl, h) || !Field(*h, "op", op)) return Got::kDamagedHeader;
    return Got::kRecord;
  }

  static bool Unchunk(const Fields& h, const std::uint8_t* data, std::size_t n,
                      std::vector<std::uint8_t>* out, std::string* why) {
    std::uint32_t size = 0;
    const auto c = h.find("compression");
    if (c == h.end() || !Field(h, "size", &size)) {
      *why = "a chunk header without its compression and size";
      return false;
    }
    return Decompress(c->second, data, n, size, out, why);
  }

  void OnConnection(const Fields& h, const std::uint8_t* data, std::size_t n) {
    std::uint32_t conn = 0;
    const auto topic = h.find("topic");
    if (!Field(h, "conn", &conn) || topic == h.end() || conn_topic_.count(conn)) return;
    Fields d;
    ParseFields(data, n, &d);
    Topic t;
    t.name = topic->second;
    t.type = d.count("type") ? d["type"] : std::string();
    t.serialization = Serialization::kRos1;
    std::size_t k = topics_.size();
    for (std::size_t j = 0; j < topics_.size(); ++j)
      if (topics_[j].name == t.name) k = j;
    if (k == topics_.size()) topics_.push_back(t);
    conn_topic_[conn] = k;
  }

  template <typename OnMessage>
  void ScanChunk(const std::vector<std::uint8_t>& chunk, std::uint64_t chunk_at,
                 OnMessage& on_message) {
    std::size_t at = 0;
    Record r;
    Fields h;
    while (at < chunk.size()) {
      std::uint8_t op = 0;
      if (!RecordAt(chunk.data(), chunk.size(), at, &r) ||
          !ParseFields(chunk.data() + r.header_at, r.header_len, &h) || !Field(h, "op", &op)) {
        Warn("chunk at byte " + std::to_string(chunk_at) + ": a damaged record at " +
             std::to_string(at) + ": the rest of the chunk is skipped");
        return;
      }
      if (op == kConnection) OnConnection(h, chunk.data() + r.data_at, r.data_len);
      if (op == kMessageData)
        on_message(h, chunk.data() + r.data_at, r.data_len,
                   MessageRef{chunk_at + 1, r.data_at, r.data_len});
      at = r.data_at + r.data_len;
    }
  }

  // Counts and times from the index at the end (connections, chunk infos) and the index data
  // after each chunk, without decompressing a chunk. False when any of it is missing or damaged.
  bool TopicsFromIndex() {
    std::vector<std::uint8_t> rec;
    std::size_t header_len = 0;
    Fields h;
    std::uint8_t op = 0;
    auto read_record = [&](std::uint64_t at, std::uint64_t* next) {
      return ReadRecord(at, &rec, &header_len, &h, &op, next) == Got::kRecord;
    };
    std::uint64_t next = 0, index_pos = 0;
    if (!read_record(kMagicSize, &next) || op != kBagHeader || !Field(h, "index_pos", &index_pos) ||
        index_pos < next || index_pos >= size_)
      return false;
    std::vector<std::uint64_t> chunks;
    for (std::uint64_t at = index_pos; at < size_; at = next) {
      if (!read_record(at, &next)) return false;
      if (op == kConnection) OnConnection(h, rec.data() + header_len, rec.size() - header_len);
      if (op == kChunkInfo) {
        std::uint64_t pos = 0;
        if (!Field(h, "chunk_pos", &pos)) return false;
        chunks.push_back(pos);
      }
    }
    std::vector<Topic> counted = topics_;
    for (Topic& t : counted) t.count = 0;
    for (const std::uint64_t pos : chunks) {
      if (!read_record(pos, &next) || op != kChunk) return false;
      // The chunk's index data records follow it: per connection, (time, offset) of each message.
      for (std::uint64_t at = next; at < index_pos; at = next) {
        if (!read_record(at, &next)) return false;
        if (op != kIndexData) break;
        std::uint32_t conn = 0, count = 0;
        if (!Field(h, "conn", &conn) || !Field(h, "count", &count)) return false;
        const std::size_t data_len = rec.size() - header_len;
        if (data_len / 12 < count) return false;
        const auto it = conn_topic_.find(conn);
        if (it == conn_topic_.end()) continue;
        Topic& t = counted[it->second];
        for (std::uint32_t e = 0; e < count; ++e) {
          const std::uint8_t* p = rec.data() + header_len + 12 * std::size_t(e);
          std::uint32_t sec, nsec;
          std::memcpy(&sec, p, 4);
          std::memcpy(&nsec, p + 4, 4);
          t.Count(StampNs(sec, nsec));
        }
      }
    }
    topics_ = std::move(counted);
    return true;
  }

  FileSource file_;
  std::uint64_t size_ = 0;
  std::vector<Topic> topics_;
  std::map<std::uint32_t, std::size_t> conn_topic_;
  bool counted_ = false, counting_ = false;
  mutable std::mutex cache_mutex_;
  mutable ChunkCache cache_;
  mutable std::vector<std::uint8_t> read_buffer_;
};

}  // namespace ros1_reader

std::unique_ptr<Bag> OpenRos1Bag(const std::string& path) {
  return std::make_unique<ros1_reader::Ros1Bag>(path);
}

}  // namespace optikin::bag

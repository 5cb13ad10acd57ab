// The MCAP reader (rosbag2's default storage), from the published specification: records of an
// opcode, a u64 length and a body; chunks compressed with zstd or lz4 (frame format) or not; the
// summary (schemas, channels, chunk indexes) and the chunks' message indexes used when present
// and their CRC holds, a linear scan of the data section when not. Every CRC the file gives (each
// chunk's, the data section's, the summary's) is checked; a zero CRC means "not computed".
#include <libdeflate.h>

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
namespace mcap_reader {

constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kDataEnd = 0x0F,
};
constexpr std::size_t kRecordHead = 9;  // opcode and u64 length
constexpr std::size_t kFooterSize = kRecordHead + 20;
// A record larger than this is taken for damage, not read (a chunk of camera frames is a few MB;
// a 4K frame uncompressed 48 MB).
constexpr std::uint64_t kMaxRecord = kMaxChunkBytes;

std::uint32_t Crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0) {
  return std::uint32_t(libdeflate_crc32(crc, p, n));
}

struct ChunkInfo {
  std::uint64_t offset = 0;  // of the chunk record
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
};

class McapBag : public Bag {
 public:
  McapBag(std::unique_ptr<Source> src, const std::string& name) : Bag(name), src_(std::move(src)) {
    std::uint8_t magic[8];
    if (!src_->ReadAt(0, 8, magic) || std::memcmp(magic, kMagic, 8) != 0)
      throw InputError(path_, "magic", "an MCAP file (it starts with \\x89MCAP0\\r\\n)");
    ReadSummary();
  }

  std::string Format() const override { return "MCAP"; }

  const std::vector<Topic>& Topics() override {
    if (!topics_known_) {
      if (!summary_ok_ || chunks_.empty() || !TopicsFromIndexes()) {
        for (Topic& t : topics_) t.count = 0;
        Scan({}, [](const Message&) {});  // counts as it goes
      }
      topics_known_ = true;
    }
    return topics_;
  }

  void Scan(const std::vector<std::size_t>& topics,
            const std::function<void(const Message&)>& f) override {
    std::vector<char> want;
    auto wanted = [&](std::size_t t) { return topics.empty() || (t < want.size() && want[t]); };
    auto mark = [&] {
      want.assign(topics_.size(), 0);
      for (const std::size_t t : topics)
        if (t < want.size()) want[t] = 1;
    };
    mark();
    const bool counting = !topics_known_;
    auto on_message = [&](Cursor& c, std::uint64_t chunk_ref, std::size_t body_at) {
      const std::uint16_t channel = c.U16();
      c.U32();  // sequence
      const std::uint64_t log_time = c.U64();
      c.U64();  // publish time
      const auto it = channel_topic_.find(channel);
      if (it == channel_topic_.end()) return;  // a channel never defined: nothing to name it by
      Topic& t = topics_[it->second];
      if (counting) t.Count(TimestampNs(log_time));
      if (want.size() != topics_.size()) mark();  // a channel added since
      if (!wanted(it->second)) return;
      Message m;
      m.topic = it->second;
      m.receive_ns = TimestampNs(log_time);
      m.ref = {chunk_ref, body_at + c.at(), c.left()};
      m.data = c.here();
      m.size = c.left();
      f(m);
    };
    if (summary_ok_ && !chunks_.empty()) {
      std::vector<std::uint8_t> rec, records;  // reused from chunk to chunk
      for (const ChunkInfo& ch : chunks_) {
        if (!ReadRecord(ch.offset, kChunk, &rec)) {
          Warn("chunk at byte " + std::to_string(ch.offset) + " cannot be read: skipped");
          continue;
        }
        if (!Decompress(rec, ch.offset, &records)) continue;
        ScanRecords(records, ch.offset + 1, on_message);
      }
      return;
    }
    LinearScan(on_message);
  }

  Bytes Read(const MessageRef& ref) const override {
    if (ref.a == 0) {
      std::vector<std::uint8_t> out(ref.c);
      if (!src_->ReadAt(ref.b, ref.c, out.data()))
        throw InputError(path_, "message at byte " + std::to_string(ref.b), "a readable message");
      return Bytes::Own(std::move(out));
    }
    std::lock_guard<std::mutex> lock(cache_mutex_);
    ChunkCache::Chunk chunk = cache_.Get(ref.a);
    if (!chunk) {
      // (The chunk record read into a buffer kept from read to read: a fresh 4 MB each time
      // costs its page faults and zeroing on every chunk.)
      std::vector<std::uint8_t> records = cache_.TakeSpare();
      if (!ReadRecord(ref.a - 1, kChunk, &read_buffer_) ||
          !DecompressQuiet(read_buffer_, &records, nullptr))
        throw InputError(path_, "chunk at byte " + std::to_string(ref.a - 1),
                         "a chunk that reads and decompresses (it did when the bag was indexed)");
      chunk = std::make_shared<const std::vector<std::uint8_t>>(std::move(records));
      cache_.Put(ref.a, chunk);
    }
    return MessageInChunk(chunk, ref, path_);
  }

 private:
  // Reads the record at `offset` (its body, in `body`), checking its opcode.
  bool ReadRecord(std::uint64_t offset, std::uint8_t op, std::vector<std::uint8_t>* body) const {
    std::uint8_t head[kRecordHead];
    if (!src_->ReadAt(offset, kRecordHead, head) || head[0] != op) return false;
    std::uint64_t len;
    std::memcpy(&len, head + 1, 8);
    if (len > kMaxRecord || len > src_->size() - offset - kRecordHead) return false;
    body->resize(std::size_t(len));
    return src_->ReadAt(offset + kRecordHead, std::size_t(len), body->data());
  }

  // A chunk's records, decompressed and checked against its CRC; a warning naming it when not.
  bool Decompress(const std::vector<std::uint8_t>& chunk, std::uint64_t offset,
                  std::vector<std::uint8_t>* out) {
    std::string why;
    if (DecompressQuiet(chunk, out, &why)) return true;
    Warn("chunk at byte " + std::to_string(offset) + ": " + why + ": its messages are skipped");
    return false;
  }

  static bool DecompressQuiet(const std::vector<std::uint8_t>& chunk,
                              std::vector<std::uint8_t>* out, std::string* why) {
    try {
      Cursor c(chunk.data(), chunk.size());
      c.U64();  // message start time
      c.U64();  // message end time
      const std::uint64_t size = c.U64();
      const std::uint32_t crc = c.U32();
      const std::string compression = c.String32();
      const std::uint64_t n = c.U64();
      if (n > c.left()) throw Truncated("records longer than the chunk");
      if (!bag::Decompress(compression, c.here(), std::size_t(n), size, out, why)) return false;
      if (crc != 0 && Crc32(out->data(), out->size()) != crc) {
        if (why) *why = "its CRC does not match its records";
        return false;
      }
      return true;
    } catch (const Truncated& e) {
      if (why) *why = std::string("cut short (") + e.what() + ")";
      return false;
    }
  }

  void OnSchema(Cursor& c) {
    const std::uint16_t id = c.U16();
    schema_name_[id] = c.String32();
  }

  void OnChannel(Cursor& c) {
    const std::uint16_t id = c.U16();
    const std::uint16_t schema = c.U16();
    Topic t;
    t.name = c.String32();
    const std::string encoding = c.String32();
    if (channel_topic_.count(id)) return;
    const auto s = schema_name_.find(schema);
    t.type = s != schema_name_.end() ? s->second : std::string();
    t.serialization = encoding == "ros1" ? Serialization::kRos1 : Serialization::kCdr;
    if (encoding != "ros1" && encoding != "cdr") t.type = encoding + ":" + t.type;  // not ROS
    // Two channels on one topic (two recorders, two QoS) are one topic here.
    for (std::size_t k = 0; k < topics_.size(); ++k)
      if (topics_[k].name == t.name) {
        channel_topic_[id] = k;
        return;
      }
    channel_topic_[id] = topics_.size();
    topics_.push_back(t);
  }

  // The records inside a chunk (schemas, channels, messages).
  template <typename OnMessage>
  void ScanRecords(const std::vector<std::uint8_t>& records, std::uint64_t chunk_ref,
                   OnMessage& on_message) {
    std::size_t at = 0;
    while (at < records.size()) {
      try {
        Cursor head(records.data() + at, records.size() - at);
        const std::uint8_t op = head.U8();
        const std::uint64_t len = head.U64();
        if (len > head.left()) throw Truncated("record longer than its chunk");
        Cursor c(head.here(), std::size_t(len));
        if (op == kSchema) OnSchema(c);
        if (op == kChannel) OnChannel(c);
        if (op == kMessage) on_message(c, chunk_ref, at + kRecordHead);
        at += kRecordHead + std::size_t(len);
      } catch (const Truncated& e) {
        Warn("chunk " + std::to_string(chunk_ref - 1) + ": a record cut short (" + e.what() +
             "): the rest of the chunk is skipped");
        return;
      }
    }
  }

  template <typename OnMessage>
  void LinearScan(OnMessage& on_message) {
    std::uint64_t at = 8;
    const std::uint64_t size = src_->size();
    std::uint32_t crc = Crc32(kMagic, 8);
    std::vector<std::uint8_t> rec, records;  // reused from record to record
    bool header_seen = false;
    while (true) {
      std::uint8_t head[kRecordHead];
      if (!src_->ReadAt(at, kRecordHead, head)) {
        if (at < size || !header_seen)
          Warn("the file ends inside a record at byte " + std::to_string(at) +
               " (cut short): what came before is kept");
        else
          Warn("the file ends without its data-end record and footer (cut short)");
        return;
      }
      std::uint64_t len;
      std::memcpy(&len, head + 1, 8);
      if (len > kMaxRecord || len > size - at - kRecordHead) {
        Warn("the record at byte " + std::to_string(at) + " runs past the end of the file (cut " +
             "short or damaged): what came before is kept");
        return;
      }
      const std::uint8_t op = head[0];
      if (op == kFooter) return;
      if (op == kDataEnd) {
        rec.resize(std::size_t(len));
        if (src_->ReadAt(at + kRecordHead, rec.size(), rec.data()) && len >= 4) {
          std::uint32_t want;
          std::memcpy(&want, rec.data(), 4);
          if (want != 0 && want != crc)
            Warn("the data section's CRC does not match its bytes (damaged)");
        }
        return;
      }
      rec.resize(std::size_t(len));
      if (!src_->ReadAt(at + kRecordHead, rec.size(), rec.data())) return;
      crc = Crc32(rec.data(), rec.size(), Crc32(head, kRecordHead, crc));
      try {
        Cursor c(rec.data(), rec.size());
        if (op == kHeader) header_seen = true;
        if (op == kSchema) OnSchema(c);
        if (op == kChannel) OnChannel(c);
        if (op == kMessage) on_message(c, 0, std::size_t(at + kRecordHead));
        if (op == kChunk && Decompress(rec, at, &records)) ScanRecords(records, at + 1, on_message);
      } catch (const Truncated& e) {
        Warn("record at byte " + std::to_string(at) + " cut short inside (" + e.what() +
             "): skipped");
      }
      at += kRecordHead + len;
    }
  }

  // The footer and summary: schemas, channels, chunk indexes. Kept only when whole and its CRC
  // holds; otherwise the data section is scanned.
  void ReadSummary() {
    const std::uint64_t size = src_->size();
    if (size < 8 + kFooterSize + 8) return;
    std::uint8_t tail[kFooterSize + 8];
    if (!src_->ReadAt(size - sizeof(tail), sizeof(tail), tail)) return;
    if (std::memcmp(tail + kFooterSize, kMagic, 8) != 0 || tail[0] != kFooter) return;
    std::uint64_t summary_start;
    std::uint32_t summary_crc;
    std::memcpy(&summary_start, tail + kRecordHead, 8);
    std::memcpy(&summary_crc, tail + kRecordHead + 16, 4);
    const std::uint64_t footer_at = size - sizeof(tail);
    if (summary_start == 0) return;
    if (summary_start < 8 || summary_start > footer_at) {
      Warn("the footer's summary offset lies outside the file: the data section is scanned");
      return;
    }
    std::vector<std::uint8_t> summary(std::size_t(footer_at - summary_start));
    if (!src_->ReadAt(summary_start, summary.size(), summary.data())) return;
    if (summary_crc != 0 &&
        Crc32(tail, kRecordHead + 16, Crc32(summary.data(), summary.size())) != summary_crc) {
      Warn("the summary's CRC does not match its bytes: the data section is scanned instead");
      return;
    }
    std::vector<ChunkInfo> chunks;
    try {
      std::size_t at = 0;
      while (at < summary.size()) {
        Cursor head(summary.data() + at, summary.size() - at);
        const std::uint8_t op = head.U8();
        const std::uint64_t len = head.U64();
        if (len > head.left()) throw Truncated("summary record past its end");
        Cursor c(head.here(), std::size_t(len));
        if (op == kSchema) OnSchema(c);
        if (op == kChannel) OnChannel(c);
        if (op == kChunkIndex) {
          ChunkInfo ch;
          c.U64();  // message start time
          c.U64();  // message end time
          ch.offset = c.U64();
          c.U64();  // the chunk record's length
          const std::uint32_t map_len = c.U32();
          Cursor m(c.here(), std::min<std::size_t>(map_len, c.left()));
          c.Skip(map_len);
          while (m.left() > 0) {
            const std::uint16_t channel = m.U16();
            ch.message_index_offsets[channel] = m.U64();
          }
          if (ch.offset < 8 || ch.offset >= size) throw Truncated("chunk index outside the file");
          chunks.push_back(ch);
        }
        at += kRecordHead + std::size_t(len);
      }
    } catch (const Truncated& e) {
      Warn(std::string("the summary cannot be read (") + e.what() +
           "): the data section is scanned instead");
      channel_topic_.clear();
      topics_.clear();
      schema_name_.clear();
      return;
    }
    std::sort(chunks.begin(), chunks.end(),
              [](const ChunkInfo& x, const ChunkInfo& y) { return x.offset < y.offset; });
    chunks_ = std::move(chunks);
    summary_ok_ = !topics_.empty();
  }

  // Counts and times from the chunks' message indexes, without decompressing a chunk. False
  // when one cannot be read (the caller then scans).
  bool TopicsFromIndexes() {
    std::vector<Topic> t = topics_;
    for (Topic& x : t) x.count = 0;
    for (const ChunkInfo& ch : chunks_)
      for (const auto& [channel, offset] : ch.message_index_offsets) {
        std::vector<std::uint8_t> rec;
        if (!ReadRecord(offset, kMessageIndex, &rec)) return false;
        const auto it = channel_topic_.find(channel);
        if (it == channel_topic_.end()) continue;
        Topic& x = t[it->second];
        try {
          Cursor c(rec.data(), rec.size());
          c.U16();
          const std::uint32_t n = c.U32();
          Cursor e(c.here(), std::min<std::size_t>(n, c.left()));
          while (e.left() >= 16) {
            x.Count(TimestampNs(e.U64()));
            e.U64();  // the message's offset in its chunk
          }
        } catch (const Truncated&) {
          return false;
        }
      }
    topics_ = std::move(t);
    return true;
  }

  std::unique_ptr<Source> src_;
  std::map<std::uint16_t, std::string> schema_name_;
  std::map<std::uint16_t, std::size_t> channel_topic_;
  std::vector<Topic> topics_;
  bool topics_known_ = false;
  bool summary_ok_ = false;
  std::vector<ChunkInfo> chunks_;
  mutable std::mutex cache_mutex_;
  mutable ChunkCache cache_;
  mutable std::vector<std::uint8_t> read_buffer_;
};

}  // namespace mcap_reader

std::unique_ptr<Bag> OpenMcap(const std::string& path) {
  return std::make_unique<mcap_reader::McapBag>(std::make_unique<FileSource>(path), path);
}

std::unique_ptr<Bag> OpenMcapBytes(std::vector<std::uint8_t> bytes, const std::string& name) {
  return std::make_unique<mcap_reader::McapBag>(std::make_unique<MemorySource>(std::move(bytes)),
                                                name);
}

}  // namespace optikin::bag

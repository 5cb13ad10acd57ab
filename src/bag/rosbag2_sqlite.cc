// rosbag2's sqlite3 storage: a folder with metadata.yaml naming its .db3 files in order (or a lone
// .db3), each with the tables `topics(id, name, type, serialization_format, ...)` and
// `messages(id, topic_id, timestamp, data)`. Messages compressed one by one (metadata.yaml's
// compression_mode "message", zstd) are decompressed; a whole file compressed ("file") is refused
// with a clear error. A file sqlite finds damaged keeps the messages read before the damage.
#include <sqlite3.h>
#include <yaml-cpp/yaml.h>
#include <zstd.h>

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include "optikin/bag/bag.h"
#include "optikin/core/error.h"

namespace optikin::bag {
// (A named namespace: the bag readers share a unity build.)
namespace sqlite_reader {

namespace fs = std::filesystem;

struct Db {
  std::string path;
  std::unique_ptr<sqlite3, int (*)(sqlite3*)> handle{nullptr, sqlite3_close};
  sqlite3* db = nullptr;                            // handle's
  std::map<std::int64_t, std::size_t> topic_of_id;  // the file's topic ids to Topics()
};

class Statement {
 public:
  Statement(sqlite3* db, const char* sql, const std::string& where) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      throw InputError(where, sql,
                       std::string("a rosbag2 sqlite3 file (") + sqlite3_errmsg(db) + ")");
  }
  ~Statement() { sqlite3_finalize(s_); }
  sqlite3_stmt* get() { return s_; }

 private:
  sqlite3_stmt* s_ = nullptr;
};

class SqliteBag : public Bag {
 public:
  explicit SqliteBag(const std::string& path) : Bag(path) {
    std::vector<std::string> files;
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
      const std::string meta = (fs::path(path) / "metadata.yaml").string();
      YAML::Node root;
      try {
        root = YAML::LoadFile(meta);
      } catch (const YAML::BadFile&) {
        throw IoError(meta + ": cannot open (a rosbag2 folder has one)");
      } catch (const YAML::Exception& e) {
        throw InputError(meta, "line " + std::to_string(e.mark.line + 1), "YAML (" + e.msg + ")");
      }
      const YAML::Node info = root["rosbag2_bagfile_information"];
      if (!info || !info.IsMap())
        throw InputError(meta, "rosbag2_bagfile_information", "rosbag2's metadata map");
      const std::string storage =
          info["storage_identifier"] ? info["storage_identifier"].as<std::string>() : "sqlite3";
      if (storage == "mcap")
        throw UsageError(path + " is a rosbag2 folder in MCAP: give its .mcap file");
      if (storage != "sqlite3")
        throw InputError(meta, "rosbag2_bagfile_information.storage_identifier",
                         "sqlite3 or mcap, got '" + storage + "'");
      const std::string mode =
          info["compression_mode"] ? info["compression_mode"].as<std::string>() : "";
      const std::string format =
          info["compression_format"] ? info["compression_format"].as<std::string>() : "";
      if (!mode.empty() && mode != "NONE" && mode != "none") {
        if (format != "zstd")
          throw InputError(meta, "rosbag2_bagfile_information.compression_format",
                           "zstd, got '" + format + "'");
        if (mode == "FILE" || mode == "file")
          throw UnsupportedError(path + ": its files are compressed whole (compression_mode " +
                                 mode +
                                 "): decompress them with `zstd -d` and edit "
                                 "metadata.yaml, or record with compression_mode message");
        compressed_messages_ = true;
      }
      const YAML::Node rel = info["relative_file_paths"];
      if (!rel || !rel.IsSequence() || rel.size() == 0)
        throw InputError(meta, "rosbag2_bagfile_information.relative_file_paths",
                         "the list of the bag's .db3 files");
      for (const YAML::Node& f : rel)
        files.push_back((fs::path(path) / f.as<std::string>()).string());
    } else {
      files.push_back(path);
    }
    for (const std::string& f : files) Open(f);
  }

  std::string Format() const override { return "rosbag2 sqlite3"; }

  const std::vector<Topic>& Topics() override {
    if (!counted_) {
      for (Db& d : dbs_) {
        Statement s(d.db,
                    "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages "
                    "GROUP BY topic_id",
                    d.path);
        int rc;
        while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
          const auto it = d.topic_of_id.find(sqlite3_column_int64(s.get(), 0));
          if (it == d.topic_of_id.end()) continue;
          Topic& t = topics_[it->second];
          const TimestampNs first = sqlite3_column_int64(s.get(), 2);
          const TimestampNs last = sqlite3_column_int64(s.get(), 3);
          if (t.count == 0 || first < t.first_ns) t.first_ns = first;
          if (t.count == 0 || last > t.last_ns) t.last_ns = last;
          t.count += std::uint64_t(sqlite3_column_int64(s.get(), 1));
        }
        if (rc != SQLITE_DONE) Warn(d.path + ": counting stopped (" + sqlite3_errmsg(d.db) + ")");
      }
      counted_ = true;
    }
    return topics_;
  }

  void Scan(const std::vector<std::size_t>& which,
            const std::function<void(const Message&)>& f) override {
    std::vector<char> want(topics_.size(), which.empty() ? 1 : 0);
    for (const std::size_t k : which)
      if (k < want.size()) want[k] = 1;
    std::vector<std::uint8_t> plain;
    for (std::size_t fi = 0; fi < dbs_.size(); ++fi) {
      Db& d = dbs_[fi];
      std::lock_guard<std::mutex> lock(mutex_);
      Statement s(d.db, "SELECT id, topic_id, timestamp, data FROM messages ORDER BY timestamp, id",
                  d.path);
      int rc;
      while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
        const auto it = d.topic_of_id.find(sqlite3_column_int64(s.get(), 1));
        if (it == d.topic_of_id.end() || !want[it->second]) continue;
        Message m;
        m.topic = it->second;
        m.receive_ns = sqlite3_column_int64(s.get(), 2);
        m.ref = {std::uint64_t(fi), std::uint64_t(sqlite3_column_int64(s.get(), 0)), 0};
        const auto* blob = static_cast<const std::uint8_t*>(sqlite3_column_blob(s.get(), 3));
        const std::size_t n = std::size_t(sqlite3_column_bytes(s.get(), 3));
        if (compressed_messages_) {
          if (!Unzstd(blob, n, &plain)) {
            Warn(d.path + ": message " + std::to_string(m.ref.b) + " does not decompress: skipped");
            continue;
          }
          m.data = plain.data();
          m.size = plain.size();
        } else {
          m.data = blob;
          m.size = n;
        }
        f(m);
      }
      if (rc != SQLITE_DONE)
        Warn(d.path + ": reading stopped (" + sqlite3_errmsg(d.db) +
             "): the messages before are kept");
    }
  }

  Bytes Read(const MessageRef& ref) const override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (ref.a >= dbs_.size()) throw InputError(path_, "message", "a message of this bag");
    const Db& d = dbs_[ref.a];
    Statement s(d.db, "SELECT data FROM messages WHERE id = ?", d.path);
    sqlite3_bind_int64(s.get(), 1, sqlite3_int64(ref.b));
    if (sqlite3_step(s.get()) != SQLITE_ROW)
      throw InputError(d.path, "message " + std::to_string(ref.b),
                       std::string("a message that reads (") + sqlite3_errmsg(d.db) + ")");
    const auto* blob = static_cast<const std::uint8_t*>(sqlite3_column_blob(s.get(), 0));
    const std::size_t n = std::size_t(sqlite3_column_bytes(s.get(), 0));
    std::vector<std::uint8_t> out;
    if (compressed_messages_) {
      if (!Unzstd(blob, n, &out))
        throw InputError(d.path, "message " + std::to_string(ref.b), "a zstd frame");
      return Bytes::Own(std::move(out));
    }
    out.assign(blob, blob + n);
    return Bytes::Own(std::move(out));
  }

 private:
  static bool Unzstd(const std::uint8_t* p, std::size_t n, std::vector<std::uint8_t>* out) {
    const unsigned long long size = ZSTD_getFrameContentSize(p, n);
    if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN || size > (1ull << 32))
      return false;
    out->resize(std::size_t(size));
    const std::size_t k = ZSTD_decompress(out->data(), out->size(), p, n);
    return !ZSTD_isError(k) && k == size;
  }

  void Open(const std::string& file) {
    Db d;
    d.path = file;
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) throw IoError(file + ": no such file");
    const int rc_open = sqlite3_open_v2(file.c_str(), &d.db, SQLITE_OPEN_READONLY, nullptr);
    d.handle.reset(d.db);  // closed whatever follows
    if (rc_open != SQLITE_OK)
      throw IoError(file + ": cannot open (" + (d.db ? sqlite3_errmsg(d.db) : "out of memory") +
                    ")");
    dbs_.push_back(std::move(d));
    Db& db = dbs_.back();
    Statement s(db.db, "SELECT id, name, type, serialization_format FROM topics", file);
    int rc;
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
      auto text = [&](int col) {
        const unsigned char* t = sqlite3_column_text(s.get(), col);
        return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
      };
      const std::string name = text(1);
      std::size_t k = topics_.size();
      for (std::size_t j = 0; j < topics_.size(); ++j)
        if (topics_[j].name == name) k = j;
      if (k == topics_.size()) {
        Topic t;
        t.name = name;
        t.type = text(2);
        const std::string ser = text(3);
        t.serialization = ser == "ros1" ? Serialization::kRos1 : Serialization::kCdr;
        if (ser != "cdr" && ser != "ros1") t.type = ser + ":" + t.type;
        topics_.push_back(t);
      }
      db.topic_of_id[sqlite3_column_int64(s.get(), 0)] = k;
    }
    if (rc != SQLITE_DONE)
      throw InputError(file, "topics",
                       std::string("rosbag2's topics table (") + sqlite3_errmsg(db.db) + ")");
  }

  std::vector<Db> dbs_;
  std::vector<Topic> topics_;
  bool counted_ = false;
  bool compressed_messages_ = false;
  mutable std::mutex mutex_;
};

}  // namespace sqlite_reader

std::unique_ptr<Bag> OpenRosbag2Sqlite(const std::string& path) {
  return std::make_unique<sqlite_reader::SqliteBag>(path);
}

}  // namespace optikin::bag

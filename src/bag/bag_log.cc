#include "optikin/bag/bag_log.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>

#include "optikin/bag/bag.h"
#include "optikin/bag/messages.h"
#include "optikin/core/error.h"
#include "optikin/io/files.h"

namespace optikin::bag {
namespace {

namespace fs = std::filesystem;

struct FrameRef {
  TimestampNs t = 0;
  MessageRef ref;
  std::size_t index = 0;  // the message's place on its topic
};

std::string Describe(const std::string& path, const Topic& t, std::size_t index) {
  return path + ": " + t.name + " message " + std::to_string(index);
}

// A bag's frames, each decoded when read.
class BagFrames : public io::FrameImages {
 public:
  BagFrames(std::shared_ptr<Bag> bag, Topic topic, std::vector<FrameRef> frames)
      : bag_(std::move(bag)), topic_(std::move(topic)), frames_(std::move(frames)) {}
  Image Read(const io::CameraFrame& frame) const override {
    const std::string where = Name(frame);
    const Bytes bytes = bag_->Read(At(frame).ref);
    return ToRgb(
        DecodeImage(bytes.data, bytes.size, topic_.serialization, KindOfType(topic_.type), where),
        where);
  }
  std::string Name(const io::CameraFrame& frame) const override {
    return Describe(bag_->path(), topic_, At(frame).index);
  }

 private:
  // The frame's key is its place in frames_.
  const FrameRef& At(const io::CameraFrame& frame) const {
    std::size_t k = frames_.size();
    try {
      k = std::stoul(frame.filename);
    } catch (const std::exception&) {
    }
    if (k >= frames_.size())
      throw InputError(bag_->path(), "frame '" + frame.filename + "'", "a frame of this bag");
    return frames_[k];
  }

  std::shared_ptr<Bag> bag_;
  Topic topic_;
  std::vector<FrameRef> frames_;
};

std::string TopicList(const std::vector<Topic>& topics, const std::vector<std::size_t>& which) {
  std::string s;
  for (const std::size_t k : which) s += (s.empty() ? "" : ", ") + topics[k].name;
  return s.empty() ? "none" : s;
}

// The topic a --...-topic option names (or the bag's only one of those kinds); npos for none.
std::size_t ChooseTopic(const Bag& bag, const std::vector<Topic>& topics,
                        const std::vector<MessageKind>& kinds, const std::string& asked,
                        const char* option, const char* what, bool several_is_error) {
  std::vector<std::size_t> of_kind;
  for (std::size_t k = 0; k < topics.size(); ++k)
    if (std::find(kinds.begin(), kinds.end(), KindOfType(topics[k].type)) != kinds.end())
      of_kind.push_back(k);
  if (!asked.empty()) {
    for (std::size_t k = 0; k < topics.size(); ++k)
      if (topics[k].name == asked) {
        if (std::find(of_kind.begin(), of_kind.end(), k) == of_kind.end())
          throw UsageError(std::string(option) + " " + asked + ": " + bag.path() + " has it as " +
                           topics[k].type + ", not " + what);
        return k;
      }
    throw UsageError(std::string(option) + " " + asked + ": " + bag.path() +
                     " has no such topic (its " + what + " topics: " + TopicList(topics, of_kind) +
                     ")");
  }
  if (of_kind.size() == 1) return of_kind[0];
  if (of_kind.size() > 1 && several_is_error)
    throw UsageError(bag.path() + " has " + std::to_string(of_kind.size()) + " " + what +
                     " topics (" + TopicList(topics, of_kind) + "): choose one with " + option);
  return std::string::npos;
}

}  // namespace

std::map<std::string, ReferenceMapping> ParseReferenceMap(const std::string& text,
                                                          const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source_name, "line " + std::to_string(e.mark.line + 1),
                     "YAML (" + e.msg + ")");
  }
  const YAML::Node joints = root.IsMap() ? root["joints"] : YAML::Node();
  if (!joints || !joints.IsMap())
    throw InputError(source_name, "joints",
                     "a map from JointState names to rover states (docs/log-format.md)");
  std::map<std::string, ReferenceMapping> out;
  for (const auto& kv : joints) {
    const std::string name = kv.first.as<std::string>();
    const std::string key = "joints." + name;
    ReferenceMapping m;
    try {
      if (kv.second.IsScalar()) {
        m.state = kv.second.as<std::string>();
      } else if (kv.second.IsMap() && kv.second["state"]) {
        m.state = kv.second["state"].as<std::string>();
        if (kv.second["scale"]) m.scale = kv.second["scale"].as<double>();
        if (kv.second["offset"]) m.offset = kv.second["offset"].as<double>();
      } else {
        throw InputError(source_name, key, "a state name, or {state, scale, offset}");
      }
    } catch (const YAML::Exception&) {
      throw InputError(source_name, key,
                       "a state name, or {state: name, scale: number, offset: number}");
    }
    if (m.state.empty() || !std::isfinite(m.scale) || m.scale == 0 || !std::isfinite(m.offset))
      throw InputError(source_name, key, "a state name and a finite, non-zero scale");
    for (const auto& [other, o] : out)
      if (o.state == m.state)
        throw InputError(
            source_name, key,
            "one JointState name per state ('" + m.state + "' is also '" + other + "')");
    out[name] = m;
  }
  return out;
}

std::map<std::string, ReferenceMapping> ReadReferenceMap(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw IoError(path + ": cannot open the reference map");
  std::string text;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) text.append(buf, n);
  std::fclose(f);
  return ParseReferenceMap(text, path);
}

io::Log ReadBagLog(const std::string& path, const BagLogOptions& o) {
  std::shared_ptr<Bag> bag = OpenBag(path);
  const std::vector<Topic> topics = bag->Topics();
  const std::size_t image =
      ChooseTopic(*bag, topics, {MessageKind::kImage, MessageKind::kCompressedImage}, o.image_topic,
                  "--image-topic", "image", true);
  if (image == std::string::npos) {
    std::string all;
    for (const Topic& t : topics) all += (all.empty() ? "" : ", ") + t.name + " (" + t.type + ")";
    throw InputError(path, "topics",
                     "an image topic (sensor_msgs/Image or sensor_msgs/CompressedImage); it has " +
                         (all.empty() ? std::string("no topic at all") : all));
  }
  const std::size_t info =
      ChooseTopic(*bag, topics, {MessageKind::kCameraInfo}, o.camera_info_topic,
                  "--camera-info-topic", "CameraInfo", false);
  const std::size_t joints =
      ChooseTopic(*bag, topics, {MessageKind::kJointState}, o.joint_states_topic,
                  "--joint-states-topic", "JointState", false);
  std::map<std::string, ReferenceMapping> mapping;
  if (!o.reference_map.empty()) mapping = ReadReferenceMap(o.reference_map);

  io::Log log;
  log.dir = path;
  std::vector<FrameRef> frames;
  std::vector<std::size_t> wanted = {image};
  if (info != std::string::npos) wanted.push_back(info);
  if (joints != std::string::npos) wanted.push_back(joints);
  std::size_t on_image = 0, on_joints = 0;
  bool have_camera = false;
  // The readings as rows of the reference table (a joint first named after some rows were read
  // leaves them an empty cell): memory as a folder log's reference/data.csv.
  std::vector<TimestampNs> reading_t;
  std::vector<std::vector<double>> reading_rows;
  std::vector<std::string> columns;
  std::map<std::string, std::size_t> column_of;
  bag->Scan(wanted, [&](const Message& m) {
    const Topic& t = topics[m.topic];
    if (m.topic == image) {
      const std::size_t index = on_image++;
      FrameRef f;
      f.ref = m.ref;
      f.index = index;
      try {
        f.t = o.receive_time
                  ? m.receive_ns
                  : DecodeStamp(m.data, m.size, t.serialization, Describe(path, t, index));
      } catch (const InputError& e) {
        log.warnings.push_back(std::string(e.what()) + ": the frame is skipped");
        return;
      }
      frames.push_back(f);
    } else if (m.topic == info && !have_camera) {
      try {
        const CameraInfoMessage c =
            DecodeCameraInfo(m.data, m.size, t.serialization, Describe(path, t, 0));
        log.camera_text = CameraInfoYaml(c, t.name);
        log.camera_text_source = path + ": " + t.name;
        have_camera = true;
      } catch (const InputError& e) {
        log.warnings.push_back(std::string(e.what()) + ": the next CameraInfo is tried");
      }
    } else if (m.topic == joints) {
      const std::size_t index = on_joints++;
      JointStateMessage j;
      try {
        j = DecodeJointState(m.data, m.size, t.serialization, Describe(path, t, index));
      } catch (const InputError& e) {
        log.warnings.push_back(std::string(e.what()) + ": the reading is skipped");
        return;
      }
      std::vector<double> row(columns.size(), io::JointTable::kEmpty);
      for (std::size_t k = 0; k < j.name.size() && k < j.position.size(); ++k) {
        std::string state = j.name[k];
        double v = j.position[k];
        if (!mapping.empty()) {
          const auto it = mapping.find(j.name[k]);
          if (it == mapping.end()) continue;  // a joint the map leaves out
          state = it->second.state;
          v = it->second.scale * v + it->second.offset;
        }
        auto [at, added] = column_of.emplace(state, columns.size());
        if (added) columns.push_back(state);
        if (row.size() < columns.size()) row.resize(columns.size(), io::JointTable::kEmpty);
        row[at->second] = v;
      }
      reading_t.push_back(o.receive_time ? m.receive_ns : j.stamp_ns);
      reading_rows.push_back(std::move(row));
    }
  });
  for (const std::string& w : bag->warnings()) log.warnings.push_back(path + ": " + w);
  if (frames.empty())
    throw InputError(path, topics[image].name,
                     "at least one frame (the topic holds " + std::to_string(topics[image].count) +
                         " readable messages)");
  // Frames in time order; one stamped at or before the frame before it is dropped.
  std::stable_sort(frames.begin(), frames.end(),
                   [](const FrameRef& a, const FrameRef& b) { return a.t < b.t; });
  std::vector<FrameRef> kept;
  std::size_t repeated = 0;
  for (const FrameRef& f : frames) {
    if (!kept.empty() && f.t <= kept.back().t) {
      ++repeated;
      continue;
    }
    kept.push_back(f);
  }
  if (repeated > 0)
    log.warnings.push_back(path + ": " + topics[image].name + ": " + std::to_string(repeated) +
                           " frame(s) stamped like the frame before them: dropped");
  for (std::size_t k = 0; k < kept.size(); ++k) {
    io::CameraFrame cf;
    cf.timestamp_ns = kept[k].t;
    cf.filename = std::to_string(k);
    log.frames.push_back(cf);
  }
  log.images = std::make_shared<BagFrames>(bag, topics[image], std::move(kept));
  if (!reading_rows.empty() && !columns.empty()) {
    std::vector<std::size_t> order(reading_rows.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return reading_t[a] < reading_t[b]; });
    io::JointTable table;
    table.joints = columns;
    for (const std::size_t k : order) {
      if (!table.timestamps_ns.empty() && reading_t[k] <= table.timestamps_ns.back()) continue;
      reading_rows[k].resize(columns.size(), io::JointTable::kEmpty);
      table.timestamps_ns.push_back(reading_t[k]);
      table.rows.push_back(std::move(reading_rows[k]));
    }
    log.reference = std::move(table);
  } else if (joints != std::string::npos && !mapping.empty()) {
    log.warnings.push_back(path + ": " + topics[joints].name +
                           ": no joint named in the reference map: no reference");
  }
  return log;
}

std::string BagInfo(const std::string& path) {
  std::unique_ptr<Bag> bag = OpenBag(path);
  const std::vector<Topic>& topics = bag->Topics();
  TimestampNs t0 = 0, t1 = 0;
  std::uint64_t total = 0;
  for (const Topic& t : topics) {
    if (t.count == 0) continue;
    if (total == 0 || t.first_ns < t0) t0 = t.first_ns;
    if (total == 0 || t.last_ns > t1) t1 = t.last_ns;
    total += t.count;
  }
  std::error_code ec;
  const auto size = fs::is_directory(path, ec) ? 0 : fs::file_size(path, ec);
  char line[512];
  std::string s;
  std::snprintf(line, sizeof(line), "Files:             %s\n", path.c_str());
  s += line;
  std::snprintf(line, sizeof(line), "Storage:           %s\n", bag->Format().c_str());
  s += line;
  if (!ec && size > 0) {
    std::snprintf(line, sizeof(line), "Bag size:          %.1f MiB\n", double(size) / 1048576.0);
    s += line;
  }
  std::snprintf(line, sizeof(line), "Duration:          %.3f s\n", double(t1 - t0) * 1e-9);
  s += line;
  std::snprintf(line, sizeof(line), "Start:             %.9f\nEnd:               %.9f\n",
                double(t0) * 1e-9, double(t1) * 1e-9);
  s += line;
  std::snprintf(line, sizeof(line), "Messages:          %llu\n", (unsigned long long)total);
  s += line;
  s += "Topics:\n";
  for (const Topic& t : topics) {
    const double span = double(t.last_ns - t.first_ns) * 1e-9;
    const double rate = t.count > 1 && span > 0 ? double(t.count - 1) / span : 0.0;
    std::snprintf(line, sizeof(line), "  %-40s %-34s %8llu msgs  %8.2f Hz  %s\n", t.name.c_str(),
                  t.type.c_str(), (unsigned long long)t.count, rate,
                  t.serialization == Serialization::kRos1 ? "ros1" : "cdr");
    s += line;
  }
  for (const std::string& w : bag->warnings()) s += "warning: " + w + "\n";
  return s;
}

std::size_t ImportBag(const io::Log& log, const std::string& out_dir,
                      std::vector<std::string>* warnings) {
  fs::create_directories(fs::path(out_dir) / "cam0" / "data");
  std::vector<io::CameraFrame> written;
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    Image im;
    try {
      im = log.ReadFrame(i);
    } catch (const Error& e) {
      if (warnings) warnings->push_back(std::string(e.what()) + ": not imported");
      continue;
    }
    io::CameraFrame f;
    f.timestamp_ns = log.frames[i].timestamp_ns;
    f.filename = std::to_string(f.timestamp_ns) + ".png";
    io::WriteImage((fs::path(out_dir) / "cam0" / "data" / f.filename).string(), im);
    written.push_back(f);
  }
  if (written.empty())
    throw InputError(log.dir, "frames",
                     "at least one frame that decodes (none of " +
                         std::to_string(log.frames.size()) + " did): nothing imported");
  io::WriteCameraIndex((fs::path(out_dir) / "cam0" / "data.csv").string(), written);
  if (log.reference) {
    fs::create_directories(fs::path(out_dir) / "reference");
    io::WriteJointTable((fs::path(out_dir) / "reference" / "data.csv").string(), *log.reference);
  }
  if (!log.camera_text.empty())
    io::WriteFileWhole((fs::path(out_dir) / "camera.yaml").string(), log.camera_text);
  return written.size();
}

}  // namespace optikin::bag

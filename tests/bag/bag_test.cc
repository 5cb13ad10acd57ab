// The bag readers on fixtures written by independent writers (data/bags/make/: the npm @mcap/core
// writer, sql.js, Debian's rosbag): every container variant lists and reads the same drive, every
// image encoding decodes to the pattern plan.py wrote, and damaged or wrong bags give their good
// frames or a clear error.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "optikin/bag/bag.h"
#include "optikin/bag/bag_log.h"
#include "optikin/bag/messages.h"
#include "optikin/core/error.h"
#include "optikin/io/camera_io.h"

namespace optikin::bag {
namespace {

namespace fs = std::filesystem;

const std::string kBags = std::string(OPTIKIN_TEST_DATA_DIR) + "/bags/";
constexpr TimestampNs kBase = TimestampNs(1700000000) * 1000000000;

std::vector<std::uint8_t> ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::string WriteTemp(const std::string& name, const std::vector<std::uint8_t>& bytes) {
  const fs::path dir = fs::temp_directory_path() / "optikin_bag_test";
  fs::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  return path;
}

// The truth's frame times (the log the fixtures were made from), on the bags' clock.
std::vector<TimestampNs> TruthTimes() {
  std::ifstream f(kBags + "rover_truth.csv");
  std::vector<TimestampNs> t;
  std::string line;
  while (std::getline(f, line))
    if (!line.empty() && line[0] != '#')
      t.push_back(kBase + std::stoll(line.substr(0, line.find(','))));
  return t;
}

struct Variant {
  std::string file;
  std::size_t frames;
  std::string format;
  std::string reference_map;  // the ROS 1 bag names its joints as a URDF would
};
void PrintTo(const Variant& v, std::ostream* os) { *os << v.file; }

class EveryContainer : public testing::TestWithParam<Variant> {};

TEST_P(EveryContainer, ListsTheDriveAndReadsItAsALog) {
  const Variant& v = GetParam();
  std::unique_ptr<Bag> bag = OpenBag(kBags + v.file);
  EXPECT_EQ(bag->Format(), v.format);
  std::map<std::string, std::uint64_t> count;
  for (const Topic& t : bag->Topics()) count[t.name] = t.count;
  EXPECT_EQ(count["/camera/image_raw/compressed"], v.frames);
  EXPECT_EQ(count["/camera/camera_info"], v.frames);
  EXPECT_GT(count["/joint_states"], 2 * v.frames);
  EXPECT_TRUE(bag->warnings().empty());

  BagLogOptions o;
  if (!v.reference_map.empty()) o.reference_map = kBags + v.reference_map;
  const io::Log log = ReadBagLog(kBags + v.file, o);
  EXPECT_TRUE(log.warnings.empty()) << log.warnings.front();
  ASSERT_EQ(log.frames.size(), v.frames);
  const std::vector<TimestampNs> truth = TruthTimes();
  for (std::size_t i = 0; i < v.frames; ++i) EXPECT_EQ(log.frames[i].timestamp_ns, truth[i]);
  const Image im = log.ReadFrame(v.frames - 1);
  EXPECT_EQ(im.width, 640);
  EXPECT_EQ(im.height, 512);
  // The CameraInfo is the log's camera, as ROS camera_info YAML.
  ASSERT_FALSE(log.camera_text.empty());
  io::CameraReadOptions ros;
  ros.format = io::CameraFormat::kRos;
  const camera::Camera cam = io::ReadCameraFromString(log.camera_text, log.camera_text_source, ros);
  EXPECT_EQ(cam.width(), 640);
  // The JointState is the reference, in the rover's state names.
  ASSERT_TRUE(log.reference.has_value());
  EXPECT_NE(std::find(log.reference->joints.begin(), log.reference->joints.end(), "rear_steer"),
            log.reference->joints.end());
  EXPECT_GT(log.reference->rows.size(), 2 * v.frames);
}

INSTANTIATE_TEST_SUITE_P(
    Bags, EveryContainer,
    testing::Values(Variant{"rover.mcap", 4, "MCAP", ""},
                    Variant{"rover_lz4_no_summary.mcap", 2, "MCAP", ""},
                    Variant{"rover_unchunked.mcap", 2, "MCAP", ""},
                    Variant{"rover.bag", 4, "ROS 1 bag", "rover_reference_map.yaml"},
                    Variant{"rover_db3", 4, "rosbag2 sqlite3", ""},
                    Variant{"rover_db3/rover_db3_0.db3", 2, "rosbag2 sqlite3", ""},
                    Variant{"rover_db3_zstd", 2, "rosbag2 sqlite3", ""}),
    [](const testing::TestParamInfo<Variant>& i) {
      std::string n = i.param.file;
      for (char& c : n)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      return n;
    });

TEST(BagLog, EveryContainerGivesTheSamePixels) {
  const Image a = ReadBagLog(kBags + "rover.mcap", {}).ReadFrame(1);
  for (const std::string f : {"rover.bag", "rover_db3", "rover_lz4_no_summary.mcap",
                              "rover_unchunked.mcap", "rover_db3_zstd"}) {
    const Image b = ReadBagLog(kBags + f, {}).ReadFrame(1);
    EXPECT_EQ(a.rgb, b.rgb) << f;
  }
}

TEST(BagLog, ReceiveTimeStampsTheFramesAsRecorded) {
  BagLogOptions o;
  o.receive_time = true;
  const io::Log log = ReadBagLog(kBags + "rover.mcap", o);
  EXPECT_EQ(log.frames[0].timestamp_ns, TruthTimes()[0] + 5000000);  // plan.py's delay
}

TEST(BagLog, TheReferenceMapRenamesAndTurnsTheJoints) {
  const io::Log plain = ReadBagLog(kBags + "rover.mcap", {});
  // rover.bag names its joints as a URDF would and counts rear_steer the other way.
  const io::Log raw = ReadBagLog(kBags + "rover.bag", {});
  EXPECT_NE(
      std::find(raw.reference->joints.begin(), raw.reference->joints.end(), "rear_steering_joint"),
      raw.reference->joints.end());
  BagLogOptions o;
  o.reference_map = kBags + "rover_reference_map.yaml";
  const io::Log mapped = ReadBagLog(kBags + "rover.bag", o);
  const std::vector<std::string> names = {"front_axle_roll", "rear_steer", "wheel_rr"};
  for (std::size_t r = 0; r < plain.reference->timestamps_ns.size(); r += 3) {
    const TimestampNs t = plain.reference->timestamps_ns[r];
    const std::vector<double> want = io::InterpolateJoints(*plain.reference, names, t);
    const std::vector<double> got = io::InterpolateJoints(*mapped.reference, names, t);
    for (std::size_t k = 0; k < names.size(); ++k) EXPECT_DOUBLE_EQ(got[k], want[k]) << names[k];
  }
}

TEST(BagLog, AReferenceMapThatContradictsItselfIsRefused) {
  try {
    ParseReferenceMap("joints:\n  a: front_steer\n  b: {state: front_steer}\n", "map.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("map.yaml: joints.b"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseReferenceMap("joints:\n  a: {state: x, scale: 0}\n", "m"), InputError);
  EXPECT_THROW(ParseReferenceMap("joints: [1, 2]\n", "m"), InputError);
  EXPECT_THROW(ParseReferenceMap("joints: {a: {scale: 2}}\n", "m"), InputError);
  EXPECT_EQ(ParseReferenceMap("joints: {a: {state: x, scale: -1, offset: 0.5}}", "m")["a"].offset,
            0.5);
}

// plan.py's pattern: pixel (u, v) of the 4 x 3 images.
std::array<int, 3> Pattern(int u, int v) {
  return {10 + 60 * u, 20 + 70 * v, 250 - 30 * u - 40 * v};
}

class EveryEncoding : public testing::TestWithParam<std::string> {};

TEST_P(EveryEncoding, DecodesToThePatternWritten) {
  std::unique_ptr<Bag> bag = OpenBag(kBags + GetParam());
  const std::vector<Topic>& topics = bag->Topics();
  ASSERT_EQ(topics.size(), 12u);
  int checked = 0;
  bag->Scan({}, [&](const Message& m) {
    const Topic& t = topics[m.topic];
    const std::string where = t.name;
    const ImageMessage im = DecodeImage(m.data, m.size, t.serialization, KindOfType(t.type), where);
    const Image rgb = ToRgb(im, where);
    if (t.name.find("bayer") != std::string::npos) {
      ASSERT_EQ(rgb.width, 8) << where;
      // A uniform (200, 100, 50) through the pattern: the inside demosaics to it again.
      for (int v = 2; v < 6; ++v)
        for (int u = 2; u < 6; ++u) {
          const std::uint8_t* p = rgb.at(u, v);
          EXPECT_EQ(int(p[0]), 200) << where << " at " << u << "," << v;
          EXPECT_EQ(int(p[1]), 100) << where;
          EXPECT_EQ(int(p[2]), 50) << where;
        }
      ++checked;
      return;
    }
    ASSERT_EQ(rgb.width, 4) << where;
    ASSERT_EQ(rgb.height, 3) << where;
    const bool grey = t.name.find("mono") != std::string::npos;
    for (int v = 0; v < 3; ++v)
      for (int u = 0; u < 4; ++u) {
        const std::array<int, 3> want = Pattern(u, v);
        for (int c = 0; c < 3; ++c)
          EXPECT_EQ(int(rgb.at(u, v)[c]), grey ? want[0] : want[std::size_t(c)])
              << where << " at " << u << "," << v << " channel " << c;
      }
    ++checked;
  });
  EXPECT_EQ(checked, 12);
}

INSTANTIATE_TEST_SUITE_P(Bags, EveryEncoding,
                         testing::Values("encodings.mcap", "encodings.bag", "encodings.db3"),
                         [](const testing::TestParamInfo<std::string>& i) {
                           return i.param.substr(i.param.find('.') + 1);
                         });

TEST(ToRgb, AnEncodingItDoesNotKnowOrTooFewBytesIsAnInputError) {
  ImageMessage m;
  m.width = 4;
  m.height = 3;
  m.step = 12;
  m.encoding = "yuv422";
  m.Own(std::vector<std::uint8_t>(36, 0));
  try {
    ToRgb(m, "bag: /cam message 3");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bag: /cam message 3: encoding"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("yuv422"), std::string::npos);
  }
  m.encoding = "rgb8";
  m.size = 35;
  EXPECT_THROW(ToRgb(m, "x"), InputError);
  m.compressed = true;
  m.format = "jpeg";
  m.Own(std::vector<std::uint8_t>(100, 7));
  EXPECT_THROW(ToRgb(m, "x"), InputError);
}

TEST(Cdr, AMessageCutShortIsAnInputErrorNamingIt) {
  std::unique_ptr<Bag> bag = OpenBag(kBags + "rover.mcap");
  const std::vector<Topic>& topics = bag->Topics();
  int seen = 0;
  bag->Scan({}, [&](const Message& m) {
    const Topic& t = topics[m.topic];
    for (std::size_t cut : {std::size_t(0), std::size_t(3), m.size / 2, m.size - 1}) {
      const std::vector<std::uint8_t> part(m.data, m.data + cut);
      const MessageKind kind = KindOfType(t.type);
      try {
        if (kind == MessageKind::kCameraInfo)
          DecodeCameraInfo(part.data(), part.size(), t.serialization, "where");
        else if (kind == MessageKind::kJointState)
          DecodeJointState(part.data(), part.size(), t.serialization, "where");
        else
          DecodeImage(part.data(), part.size(), t.serialization, kind, "where");
        // Cut before its header ends, every message is refused; cut later, one whose missing
        // part optikin does not read (a CameraInfo's roi) may pass.
        if (cut < 8) ADD_FAILURE() << t.name << " cut at " << cut;
      } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("where: ", 0), 0u) << e.what();
      }
    }
    ++seen;
  });
  EXPECT_EQ(seen, 28);
}

TEST(Damaged, AnMcapCutShortKeepsTheFramesBeforeTheCut) {
  std::vector<std::uint8_t> bytes = ReadFile(kBags + "rover.mcap");
  bytes.resize(bytes.size() * 3 / 5);  // inside the third of four chunks; the summary is lost
  const std::string path = WriteTemp("cut.mcap", bytes);
  const io::Log log = ReadBagLog(path, {});
  EXPECT_EQ(log.frames.size(), 2u);
  ASSERT_FALSE(log.warnings.empty());
  EXPECT_NE(log.warnings.front().find("cut short"), std::string::npos) << log.warnings.front();
  EXPECT_EQ(log.ReadFrame(1).width, 640);
}

TEST(Damaged, AnMcapChunkThatFailsItsCrcLosesItsFramesOnly) {
  for (const bool summary : {true, false}) {
    std::vector<std::uint8_t> bytes = ReadFile(kBags + "rover.mcap");
    // The second chunk (after the header and the first chunk): a byte inside its compressed
    // records changed.
    std::size_t at = 8, chunk = 0;
    while (true) {
      std::uint64_t len;
      std::memcpy(&len, &bytes[at + 1], 8);
      if (bytes[at] == 0x06 && ++chunk == 2) {
        bytes[at + 9 + len / 2] ^= 0x5a;
        break;
      }
      at += 9 + len;
    }
    if (!summary) bytes.resize(bytes.size() - 40);  // the footer gone too: a linear scan
    const io::Log log = ReadBagLog(WriteTemp("crc.mcap", bytes), {});
    EXPECT_EQ(log.frames.size(), 3u) << summary;
    bool named = false;
    for (const std::string& w : log.warnings)
      named = named || w.find("chunk at byte") != std::string::npos;
    EXPECT_TRUE(named) << summary;
  }
}

TEST(Damaged, ADb3CutShortGivesWhatItCanOrAClearError) {
  std::vector<std::uint8_t> bytes = ReadFile(kBags + "rover_db3/rover_db3_0.db3");
  for (const double keep : {0.9, 0.5, 0.1}) {
    std::vector<std::uint8_t> part(bytes.begin(),
                                   bytes.begin() + long(double(bytes.size()) * keep));
    const std::string path = WriteTemp("cut.db3", part);
    try {
      const io::Log log = ReadBagLog(path, {});
      EXPECT_LE(log.frames.size(), 2u);
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

TEST(Damaged, ARos1BagCutShortKeepsTheFramesBeforeTheCut) {
  // Cut short, a ROS 1 bag has lost its index (at the end); the records before the cut are read.
  std::vector<std::uint8_t> bytes = ReadFile(kBags + "rover.bag");
  bytes.resize(bytes.size() * 3 / 5);
  BagLogOptions o;
  o.reference_map = kBags + "rover_reference_map.yaml";
  const io::Log log = ReadBagLog(WriteTemp("cut.bag", bytes), o);
  EXPECT_GE(log.frames.size(), 1u);
  EXPECT_LT(log.frames.size(), 4u);
  ASSERT_FALSE(log.warnings.empty());
  EXPECT_NE(log.warnings.front().find("cut short"), std::string::npos) << log.warnings.front();
  EXPECT_EQ(log.ReadFrame(0).width, 640);
  ASSERT_TRUE(log.reference.has_value());
}

TEST(Damaged, ARos1ChunkThatDoesNotDecompressLosesItsMessagesOnly) {
  std::vector<std::uint8_t> bytes = ReadFile(kBags + "rover.bag");
  // The lz4 frame of the second chunk: a byte inside its data changed (its checksum then fails).
  std::size_t seen = 0, at = 0;
  const std::string tag = "compression=lz4";
  for (std::size_t k = 0; k + tag.size() < bytes.size(); ++k)
    if (std::memcmp(&bytes[k], tag.data(), tag.size()) == 0 && ++seen == 2) {
      at = k;
      break;
    }
  ASSERT_GT(at, 0u);
  bytes[at + 200] ^= 0x5a;
  BagLogOptions o;
  o.reference_map = kBags + "rover_reference_map.yaml";
  const io::Log log = ReadBagLog(WriteTemp("bad_chunk.bag", bytes), o);
  EXPECT_GE(log.frames.size(), 2u);
  EXPECT_LT(log.frames.size(), 4u);
  bool named = false;
  for (const std::string& w : log.warnings)
    named = named || w.find("chunk at byte") != std::string::npos;
  EXPECT_TRUE(named);
}

// A minimal MCAP of our own (for bags the fixtures cannot be: no image at all, an empty topic).
struct McapBuilder {
  std::vector<std::uint8_t> b = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
  void Record(std::uint8_t op, const std::vector<std::uint8_t>& body) {
    b.push_back(op);
    const std::uint64_t n = body.size();
    for (int k = 0; k < 8; ++k) b.push_back(std::uint8_t(n >> (8 * k)));
    b.insert(b.end(), body.begin(), body.end());
  }
  static void Str(std::vector<std::uint8_t>* body, const std::string& s) {
    for (int k = 0; k < 4; ++k) body->push_back(std::uint8_t(s.size() >> (8 * k)));
    body->insert(body->end(), s.begin(), s.end());
  }
  void Channel(std::uint16_t id, const std::string& topic, const std::string& type) {
    std::vector<std::uint8_t> schema = {std::uint8_t(id), 0};
    Str(&schema, type);
    Str(&schema, "ros2msg");
    Str(&schema, "");
    Record(0x03, schema);
    std::vector<std::uint8_t> ch = {std::uint8_t(id), 0, std::uint8_t(id), 0};
    Str(&ch, topic);
    Str(&ch, "cdr");
    ch.insert(ch.end(), {0, 0, 0, 0});
    Record(0x04, ch);
  }
  std::vector<std::uint8_t> Finish() {
    Record(0x0F, {0, 0, 0, 0});
    Record(0x02, std::vector<std::uint8_t>(20, 0));
    b.insert(b.end(), {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'});
    return b;
  }
};

TEST(BagLog, ABagWithoutFramesIsAnErrorNamingIt) {
  McapBuilder none;
  std::vector<std::uint8_t> header;
  McapBuilder::Str(&header, "ros2");
  McapBuilder::Str(&header, "test");
  none.Record(0x01, header);
  none.Channel(1, "/joint_states", "sensor_msgs/msg/JointState");
  McapBuilder empty = none;
  const std::string no_image = WriteTemp("no_image.mcap", none.Finish());
  try {
    ReadBagLog(no_image, {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(no_image + ": topics: an image topic"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("/joint_states"), std::string::npos) << e.what();
  }
  empty.Channel(2, "/camera/image_raw", "sensor_msgs/msg/Image");
  const std::string no_frame = WriteTemp("no_frame.mcap", empty.Finish());
  try {
    ReadBagLog(no_frame, {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/camera/image_raw: at least one frame"),
              std::string::npos)
        << e.what();
  }
}

TEST(BagLog, SeveralImageTopicsOrOneNotThereIsAUsageErrorListingThem) {
  try {
    ReadBagLog(kBags + "encodings.mcap", {});
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--image-topic"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("/enc/png"), std::string::npos) << e.what();
  }
  BagLogOptions o;
  o.image_topic = "/camera/nope";
  EXPECT_THROW(ReadBagLog(kBags + "rover.mcap", o), UsageError);
  o.image_topic = "/joint_states";
  EXPECT_THROW(ReadBagLog(kBags + "rover.mcap", o), UsageError);
  o.image_topic = "/enc/png";
  EXPECT_EQ(ReadBagLog(kBags + "encodings.mcap", o).frames.size(), 1u);
}

TEST(OpenBag, AFileThatIsNoBagIsAnInputErrorSayingWhatWasExpected) {
  const std::string path = WriteTemp("not.mcap", {'h', 'e', 'l', 'l', 'o'});
  try {
    OpenBag(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("MCAP"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OpenBag(kBags + "no_such.bag"), IoError);
  EXPECT_TRUE(IsBag(kBags + "rover_db3"));
  EXPECT_FALSE(IsBag(kBags + "make"));
}

TEST(OpenBag, TwoThreadsReadFramesAtOnce) {
  const io::Log log = ReadBagLog(kBags + "rover.mcap", {});
  std::vector<Image> a(log.frames.size()), b(log.frames.size());
  std::thread t([&] {
    for (std::size_t i = 0; i < log.frames.size(); ++i) a[i] = log.ReadFrame(i);
  });
  for (std::size_t i = log.frames.size(); i-- > 0;) b[i] = log.ReadFrame(i);
  t.join();
  for (std::size_t i = 0; i < log.frames.size(); ++i) EXPECT_EQ(a[i].rgb, b[i].rgb);
}

}  // namespace
}  // namespace optikin::bag

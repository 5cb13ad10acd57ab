// The log format: what the writer writes the reader reads back exactly; malformed logs give
// clear errors naming the file and line.
#include "optikin/io/log.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "optikin/core/error.h"

namespace optikin::io {
namespace {

namespace fs = std::filesystem;

class LogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() /
            ("optikin_log_test_" + std::to_string(getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_ + "/cam0/data");
    fs::create_directories(dir_ + "/reference");
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Write(const std::string& rel, const std::string& text) {
    std::ofstream(dir_ + "/" + rel) << text;
  }
  void Images(std::initializer_list<const char*> names) {
    for (const char* n : names) Write(std::string("cam0/data/") + n, "x");
  }
  std::string dir_;
};

TEST_F(LogTest, WriterAndReaderAgree) {
  std::vector<CameraFrame> frames = {{100, "100.png"}, {66666767, "66666767.png"}};
  Images({"100.png", "66666767.png"});
  WriteCameraIndex(dir_ + "/cam0/data.csv", frames);
  JointTable t;
  t.joints = {"front_steer", "wheel_fl"};
  t.timestamps_ns = {3000000, 13000000};
  t.rows = {{0.1234567890123, -2.5e-7}, {JointTable::kEmpty, 6.283185307179586}};
  WriteJointTable(dir_ + "/reference/data.csv", t);
  const Log log = ReadLog(dir_);
  ASSERT_EQ(log.frames.size(), 2u);
  EXPECT_EQ(log.frames[1].timestamp_ns, 66666767);
  EXPECT_EQ(log.frames[1].filename, "66666767.png");
  ASSERT_TRUE(log.reference);
  EXPECT_EQ(log.reference->joints, t.joints);
  EXPECT_EQ(log.reference->timestamps_ns, t.timestamps_ns);
  EXPECT_EQ(log.reference->rows[0], t.rows[0]);
  EXPECT_TRUE(std::isnan(log.reference->rows[1][0]));
  EXPECT_EQ(log.reference->rows[1][1], t.rows[1][1]);
  EXPECT_FALSE(log.truth);
}

TEST_F(LogTest, ImagesRoundTripLosslessAsPng) {
  Image im;
  im.width = 5;
  im.height = 3;
  for (int i = 0; i < 45; ++i) im.rgb.push_back(std::uint8_t(i * 5));
  WriteImage(dir_ + "/cam0/data/a.png", im);
  const Image back = ReadImage(dir_ + "/cam0/data/a.png");
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.rgb, im.rgb);
  EXPECT_THROW(ReadImage(dir_ + "/cam0/data/missing.png"), IoError);
}

void ExpectInputError(const std::function<void()>& f, std::initializer_list<const char*> says) {
  try {
    f();
    FAIL() << "no error";
  } catch (const InputError& e) {
    for (const char* s : says)
      EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << e.what();
  }
}

TEST_F(LogTest, MalformedLogsNameTheProblem) {
  Images({"1.png", "2.png"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n1,1.png\n1,2.png\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"cam0/data.csv", "line 3", "duplicate time stamp 1"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n2,2.png\n1,1.png\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"line 3", "time stamps must increase"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n1,1.png\n2,2.png\n3,3.png\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"1 image file(s) missing", "3.png (line 4)"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n1\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"line 2", "expected 2 columns"});
  Write("cam0/data.csv", "timestamp,filename\n1,1.png\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"line 1", "header"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n1.5e9,1.png\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"line 2", "integer nanoseconds"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n1,1.png\n");
  Write("reference/data.csv", "#timestamp [ns],front_steer,wheel_fl\n5,0.1\n");
  ExpectInputError([&] { ReadLog(dir_); },
                   {"reference/data.csv", "line 2", "expected 3 columns, got 2"});
  Write("reference/data.csv", "#timestamp [ns],front_steer,wheel_fl\n5,0.1,abc\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"column `wheel_fl`", "'abc'"});
  Write("reference/data.csv", "#timestamp [ns],front_steer,front_steer\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"appears twice"});
  Write("reference/data.csv", "#timestamp [ns],front_steer\n5,nan\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"finite number or an empty cell"});
  fs::remove(dir_ + "/cam0/data.csv");
  ExpectInputError([&] { ReadLog(dir_); }, {"cam0/data.csv", "missing"});
  EXPECT_THROW(ReadLog(dir_ + "/nope"), IoError);
}

}  // namespace
}  // namespace optikin::io

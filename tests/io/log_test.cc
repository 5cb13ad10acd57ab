// The log format: what the writer writes the reader reads back exactly; malformed logs give
// clear errors naming the file and line.
#include "optikin/io/log.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "expect_input_error.h"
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

using test_util::ExpectInputError;

TEST_F(LogTest, MissingImagesAreMarkedAndNamedNotAnError) {
  Images({"1.png", "2.png"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n1,1.png\n2,2.png\n3,3.png\n4,4.png\n");
  const Log log = ReadLog(dir_);
  ASSERT_EQ(log.frames.size(), 4u);
  EXPECT_FALSE(log.frames[0].missing);
  EXPECT_FALSE(log.frames[1].missing);
  EXPECT_TRUE(log.frames[2].missing);
  EXPECT_TRUE(log.frames[3].missing);
  ASSERT_EQ(log.warnings.size(), 1u);
  EXPECT_NE(log.warnings[0].find("2 of 4 image file(s) missing"), std::string::npos)
      << log.warnings[0];
  EXPECT_NE(log.warnings[0].find("3.png, 4.png"), std::string::npos) << log.warnings[0];
  try {
    ReadImage(log.ImagePath(2));
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
  Write("cam0/data/2.png", "\x89PNG\r\n\x1a\n cut");
  try {
    ReadImage(log.ImagePath(1));
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot read the image (corrupt"), std::string::npos)
        << e.what();
  }
}

TEST_F(LogTest, ATableCutShortLosesItsLastLineWithAWarning) {
  Images({"1.png", "2.png"});
  // The camera index cut in the middle of a time stamp: that line does not read and is dropped.
  Write("cam0/data.csv", "#timestamp [ns],filename\n1,1.png\n2,2.png\n30");
  // The reference cut in the middle of a number that still reads ("0.2" of "0.25").
  Write("reference/data.csv", "#timestamp [ns],front_steer\n1,0.1\n2,0.15\n3,0.2");
  const Log log = ReadLog(dir_);
  EXPECT_EQ(log.frames.size(), 2u);
  ASSERT_TRUE(log.reference);
  EXPECT_EQ(log.reference->rows.size(), 2u);
  ASSERT_EQ(log.warnings.size(), 2u);
  EXPECT_NE(log.warnings[0].find("cam0/data.csv: line 4 has no line end"), std::string::npos)
      << log.warnings[0];
  EXPECT_NE(log.warnings[1].find("reference/data.csv: line 4 has no line end"), std::string::npos)
      << log.warnings[1];
  // A cut index line that still reads is kept (its image file decides): here 3.png is missing.
  Write("cam0/data.csv", "#timestamp [ns],filename\n1,1.png\n2,2.png\n3,3.p");
  const Log cut = ReadLog(dir_);
  ASSERT_EQ(cut.frames.size(), 3u);
  EXPECT_TRUE(cut.frames[2].missing);
  // Only the last line: a short line inside the file is still an error.
  Write("reference/data.csv", "#timestamp [ns],front_steer,wheel_fl\n5,0.1\n6,0.1,0.2");
  ExpectInputError([&] { ReadLog(dir_); },
                   {"reference/data.csv", "line 2", "expected 3 columns, got 2"});
}

TEST_F(LogTest, MalformedLogsNameTheProblem) {
  Images({"1.png", "2.png"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n1,1.png\n1,2.png\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"cam0/data.csv", "line 3", "duplicate time stamp 1"});
  Write("cam0/data.csv", "#timestamp [ns],filename\n2,2.png\n1,1.png\n");
  ExpectInputError([&] { ReadLog(dir_); }, {"line 3", "time stamps must increase"});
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
  Write("reference/data.csv", "#timestamp [ns],front_steer\n5,0.1\n");
  Write("cam0/data.csv", "#timestamp [ns],filename\n");  // an index with only its header
  ExpectInputError([&] { ReadLog(dir_); }, {"cam0/data.csv", "at least one frame"});
  fs::remove(dir_ + "/cam0/data.csv");
  ExpectInputError([&] { ReadLog(dir_); }, {"cam0/data.csv", "missing"});
  EXPECT_THROW(ReadLog(dir_ + "/nope"), IoError);
}

}  // namespace
}  // namespace optikin::io

// replay::RunLog on a small rendered log: decoding the next image on a second thread changes
// nothing, a frame that cannot be read is counted and written as failed, and a stop request ends
// the run with every file closed. Smoothing the wheels writes every frame in order, the other
// states and methods as they were.
#include "optikin/replay/runner.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "optikin/io/camera_io.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/states_io.h"
#include "optikin/sim/synth.h"

namespace optikin::replay {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

class RunLogTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = (fs::temp_directory_path() / ("optikin_runlog_" + std::to_string(getpid()))).string();
    fs::remove_all(dir_);
    sim::SynthOptions o;
    o.preset = "short";
    o.fps = 5;
    o.duration_s = 1.2;
    o.width = 640;  // a quarter of the pixels: the same code paths, a quarter of the time
    o.height = 512;
    sim::Synthesize(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml", o, dir_ + "/log");
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  RunResult Run(const std::string& out, bool prefetch, const std::atomic<bool>* stop = nullptr,
                std::vector<TimestampNs>* skipped = nullptr, const std::string& smooth = "none",
                std::size_t smooth_lag = 1000) {
    const io::Log log = io::ReadLog(dir_ + "/log");
    io::RoverSetup setup = io::ReadRoverSetup(log.rover_file);
    setup.camera = io::ReadCamera(log.camera_file);  // the log's (scaled) camera
    fs::create_directories(out);
    RunOptions o;
    o.methods = {{"joint", out + "/joint.csv", out + "/joint.jsonl"},
                 {"sequential", out + "/sequential.csv", ""}};
    o.prefetch_images = prefetch;
    o.stop = stop;
    o.smooth = smooth;
    o.smooth_lag = smooth_lag;
    if (skipped)
      o.skipped = [skipped](TimestampNs t, const std::string&) { skipped->push_back(t); };
    return RunLog(log, setup, o);
  }

  static std::string dir_;
};
std::string RunLogTest::dir_;

TEST_F(RunLogTest, DecodingAheadGivesTheSameResults) {
  const RunResult a = Run(dir_ + "/a", true);
  const RunResult b = Run(dir_ + "/b", false);
  ASSERT_EQ(a.processed, 6u);
  EXPECT_EQ(b.processed, 6u);
  ASSERT_EQ(a.methods.size(), 2u);
  EXPECT_EQ(a.methods[0].ms_per_frame.size(), 6u);
  EXPECT_EQ(a.read_ms.size(), 6u);
  for (const char* f : {"/joint.csv", "/sequential.csv", "/joint.jsonl"}) {
    const std::string x = ReadAll(dir_ + "/a" + f), y = ReadAll(dir_ + "/b" + f);
    // The status columns hold no times: the files match byte for byte.
    EXPECT_FALSE(x.empty()) << f;
    EXPECT_EQ(x, y) << f;
  }
}

TEST_F(RunLogTest, AnUnreadableFrameIsCountedAndTheRunGoesOn) {
  const io::Log log = io::ReadLog(dir_ + "/log");
  const std::string victim = log.ImagePath(2);
  const std::string saved = ReadAll(victim);
  std::ofstream(victim) << "not a png";
  std::vector<TimestampNs> skipped;
  const RunResult r = Run(dir_ + "/c", true, nullptr, &skipped);
  std::ofstream(victim, std::ios::binary) << saved;
  EXPECT_EQ(r.skipped, 1);
  ASSERT_EQ(skipped.size(), 1u);
  EXPECT_EQ(skipped[0], log.frames[2].timestamp_ns);
  const io::StatesTable t = io::ReadStates(dir_ + "/c/joint.csv");
  ASSERT_EQ(t.timestamps_ns.size(), 6u);
  EXPECT_EQ(t.status[2], "failed");
  EXPECT_TRUE(std::isfinite(t.values[3][0])) << "the next frame is estimated";
}

TEST_F(RunLogTest, SmoothingTheWheelsChangesOnlyTheirColumns) {
  const io::Log log = io::ReadLog(dir_ + "/log");
  const std::string victim = log.ImagePath(4);
  const std::string saved = ReadAll(victim);
  std::ofstream(victim) << "not a png";
  const RunResult plain = Run(dir_ + "/e", true);
  // A lag of 2: frames are handed out while the run goes on, and the rest at its end.
  const RunResult smoothed = Run(dir_ + "/f", true, nullptr, nullptr, "wheels", 2);
  std::ofstream(victim, std::ios::binary) << saved;
  EXPECT_EQ(plain.smoothed, "none");
  EXPECT_EQ(smoothed.smoothed, "wheels");
  EXPECT_EQ(ReadAll(dir_ + "/e/sequential.csv"), ReadAll(dir_ + "/f/sequential.csv"));
  const io::StatesTable a = io::ReadStates(dir_ + "/e/joint.csv");
  const io::StatesTable b = io::ReadStates(dir_ + "/f/joint.csv");
  ASSERT_EQ(b.timestamps_ns, a.timestamps_ns);
  ASSERT_EQ(b.timestamps_ns.size(), 6u);
  EXPECT_EQ(b.status, a.status);
  EXPECT_EQ(b.status[4], "failed");
  int wheel_changes = 0;
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    const bool wheel = a.joints[j].rfind("wheel_", 0) == 0;
    for (std::size_t f = 0; f < a.timestamps_ns.size(); ++f) {
      if (!std::isfinite(a.values[f][j])) {
        EXPECT_FALSE(std::isfinite(b.values[f][j]));
        continue;
      }
      if (!wheel) {
        EXPECT_EQ(b.values[f][j], a.values[f][j]) << a.joints[j] << " frame " << f;
        EXPECT_EQ(b.sigmas[f][j], a.sigmas[f][j]) << a.joints[j] << " frame " << f;
      }
      wheel_changes += wheel && b.values[f][j] != a.values[f][j];
    }
  }
  EXPECT_GT(wheel_changes, 0);
}

TEST_F(RunLogTest, AStopRequestEndsTheRunWithTheFilesClosed) {
  std::atomic<bool> stop{true};
  const RunResult r = Run(dir_ + "/d", true, &stop);
  EXPECT_TRUE(r.interrupted);
  EXPECT_EQ(r.processed, 0u);
  EXPECT_TRUE(fs::exists(dir_ + "/d/joint.csv"));
  EXPECT_FALSE(fs::exists(dir_ + "/d/joint.csv.partial"));
  EXPECT_EQ(io::ReadStates(dir_ + "/d/joint.csv").timestamps_ns.size(), 0u);
}

}  // namespace
}  // namespace optikin::replay

// The `optikin` command as a user runs it: exit codes and what it prints.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "optikin/io/states_io.h"

namespace {

namespace io = optikin::io;

struct Result {
  int code;
  std::string out;  // stdout and stderr together
};

Result RunOptikin(const std::string& args) {
  const std::string cmd = std::string(OPTIKIN_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

const std::string kData = std::string(OPTIKIN_TEST_DATA_DIR) + "/cameras/";

TEST(Cli, CameraInfoDescribesTheDefaultCamera) {
  const Result r =
      RunOptikin("camera info " + std::string(OPTIKIN_SOURCE_DIR) + "/calib/fisheye_190.yaml");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("kannala_brandt"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1280 x 1024"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("vertical:     190."), std::string::npos) << r.out;
}

TEST(Cli, CameraInfoJsonChoosesTheNamedCamera) {
  const Result r = RunOptikin("camera info " + kData + "kalibr_camchain.yaml --camera cam1 --json");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"model\": \"double_sphere\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"format\": \"kalibr\""), std::string::npos) << r.out;
}

TEST(Cli, ConvertWritesALoadableFile) {
  const auto out = std::filesystem::temp_directory_path() /
                   ("optikin_cli_" + std::to_string(getpid()) + ".yaml");
  Result r = RunOptikin("camera convert " + kData + "basalt_calibration.json " + out.string() +
                        " --to kalibr");
  EXPECT_EQ(r.code, 0) << r.out;
  r = RunOptikin("camera info " + out.string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("(kalibr)"), std::string::npos) << r.out;
  std::filesystem::remove(out);
}

TEST(Cli, SynthWritesALogAndRefusesToOverwriteIt) {
  const auto out =
      std::filesystem::temp_directory_path() / ("optikin_cli_synth_" + std::to_string(getpid()));
  std::filesystem::remove_all(out);
  const std::string args =
      "synth --preset short --duration 0.2 --fps 10 --width 160 --height 128 --out " + out.string();
  Result r = RunOptikin(args);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote 2 frames"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(out / "truth" / "data.csv"));
  r = RunOptikin(args);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("not empty"), std::string::npos) << r.out;
  r = RunOptikin("synth --preset dataset9 --out " + out.string() + "_x");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("unknown preset"), std::string::npos) << r.out;
  std::filesystem::remove_all(out);
}

int CountLines(const std::filesystem::path& path) {
  FILE* f = std::fopen(path.c_str(), "r");
  if (!f) return -1;
  int n = 0;
  for (int c; (c = std::fgetc(f)) != EOF;) n += c == '\n';
  std::fclose(f);
  return n;
}

TEST(Cli, MeasureWritesOneLinePerFrameAndSkipsACorruptFrame) {
  const auto log =
      std::filesystem::temp_directory_path() / ("optikin_cli_measure_" + std::to_string(getpid()));
  const auto out = log.string() + "_out";
  std::filesystem::remove_all(log);
  std::filesystem::remove_all(out);
  Result r = RunOptikin("synth --preset short --duration 0.6 --fps 5 --out " + log.string());
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunOptikin("measure " + log.string() + " --out " + out);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("3 frames (0 skipped): 48 tag corners"), std::string::npos) << r.out;
  EXPECT_EQ(CountLines(std::filesystem::path(out) / "measurements.jsonl"), 3);
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::path(out) / "measurements.jsonl.partial"));
  // A frame cut short on disk is skipped and named; the others are measured.
  std::filesystem::resize_file(log / "cam0" / "data" / "200000000.png", 100);
  r = RunOptikin("measure " + log.string() + " --out " + out + " --predict none");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("skipped frame 200000000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("3 frames (1 skipped)"), std::string::npos) << r.out;
  EXPECT_EQ(CountLines(std::filesystem::path(out) / "measurements.jsonl"), 2);
  r = RunOptikin("measure " + log.string() + " --out " + out + " --predict sometimes");
  EXPECT_EQ(r.code, 2) << r.out;
  std::filesystem::remove_all(log);
  std::filesystem::remove_all(out);
}

TEST(Cli, EstimateWritesOneRowPerFrameForBothMethods) {
  const auto log =
      std::filesystem::temp_directory_path() / ("optikin_cli_estimate_" + std::to_string(getpid()));
  const auto out = std::filesystem::path(log.string() + "_out");
  std::filesystem::remove_all(log);
  std::filesystem::remove_all(out);
  Result r = RunOptikin("synth --preset short --duration 1.2 --fps 5 --out " + log.string());
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunOptikin("estimate " + log.string() + " --out " + out.string() +
                 " --method both --write-measurements");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("against the truth"), std::string::npos) << r.out;
  for (const char* suffix : {"", "_sequential"}) {
    const auto states = io::ReadStates((out / (std::string("states") + suffix + ".csv")).string());
    ASSERT_EQ(states.timestamps_ns.size(), 6u) << suffix;
    ASSERT_EQ(states.joints.size(), 10u);
    for (std::size_t i = 0; i < 6; ++i) {
      EXPECT_NE(states.status[i], "failed") << suffix << " row " << i;
      for (std::size_t j = 0; j < 10; ++j) {
        EXPECT_TRUE(std::isfinite(states.values[i][j])) << suffix << " " << states.joints[j];
        EXPECT_GT(states.sigmas[i][j], 0) << suffix << " " << states.joints[j];
      }
    }
    EXPECT_EQ(CountLines(out / (std::string("covariance") + suffix + ".jsonl")), 6);
  }
  EXPECT_TRUE(std::filesystem::exists(out / "truth_summary.json"));
  // Again from the measurements file, with one frame's line missing: that row is empty.
  const auto measurements = out / "measurements.jsonl";
  {
    std::ifstream in(measurements);
    std::ofstream cut(out / "cut.jsonl");
    std::string line;
    for (int i = 0; std::getline(in, line); ++i)
      if (i != 3) cut << line << '\n';
  }
  r = RunOptikin("estimate " + log.string() + " --out " + (out / "again").string() +
                 " --measurements " + (out / "cut.jsonl").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto again = io::ReadStates((out / "again" / "states.csv").string());
  ASSERT_EQ(again.timestamps_ns.size(), 6u);
  EXPECT_EQ(again.status[3], "no_measurements");
  EXPECT_TRUE(std::isnan(again.values[3][0]));
  EXPECT_TRUE(std::isfinite(again.values[4][0]));
  r = RunOptikin("estimate " + log.string() + " --out " + out.string() + " --method guess");
  EXPECT_EQ(r.code, 2) << r.out;
  r = RunOptikin("estimate " + log.string() + " --out " + out.string() + " --use tags,lasers");
  EXPECT_EQ(r.code, 2) << r.out;
  std::filesystem::remove_all(log);
  std::filesystem::remove_all(out);
}

TEST(Cli, ErrorsHaveDocumentedExitCodes) {
  Result r = RunOptikin("camera info /nonexistent.yaml");
  EXPECT_EQ(r.code, 5) << r.out;  // io
  EXPECT_NE(r.out.find("/nonexistent.yaml"), std::string::npos);
  r = RunOptikin("camera info " + kData + "kalibr_camchain.yaml --camera cam7");
  EXPECT_EQ(r.code, 3) << r.out;  // input
  EXPECT_NE(r.out.find("cam7"), std::string::npos);
  r = RunOptikin("camera convert " + kData +
                 "ocamcalib_calib_results.txt /tmp/never.yaml --to kalibr");
  EXPECT_EQ(r.code, 4) << r.out;  // unsupported
  EXPECT_FALSE(std::filesystem::exists("/tmp/never.yaml"));
  r = RunOptikin("camera info " + kData + "opencv_fisheye.yaml --format matlab");
  EXPECT_EQ(r.code, 2) << r.out;  // usage
  r = RunOptikin("camera frobnicate");
  EXPECT_EQ(r.code, 2) << r.out;
}

}  // namespace

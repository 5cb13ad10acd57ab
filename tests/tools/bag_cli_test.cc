// Bags as a user gives them to the `optikin` command (docs/log-format.md, "Bags"): every command
// that takes a log folder takes a bag, `optikin log info` and `optikin log import`, and the
// errors a wrong bag gets.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "run_optikin.h"

namespace optikin_bag_cli_test {

namespace fs = std::filesystem;

using optikin_cli_testing::Result;
using optikin_cli_testing::RunOptikin;

const std::string kBags = std::string(OPTIKIN_TEST_DATA_DIR) + "/bags/";
const std::string kRover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string Fresh(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / "optikin_bag_cli" / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d.string();
}

TEST(BagCli, LogInfoListsTheTopicsLikeRos2BagInfo) {
  const Result r = RunOptikin("log info " + kBags + "rover.mcap");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("Storage:           MCAP"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("/camera/image_raw/compressed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sensor_msgs/msg/JointState"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("15.00 Hz"), std::string::npos) << r.out;
  const Result ros1 = RunOptikin("log info " + kBags + "rover.bag");
  ASSERT_EQ(ros1.code, 0) << ros1.out;
  EXPECT_NE(ros1.out.find("ROS 1 bag"), std::string::npos) << ros1.out;
  const Result folder = RunOptikin("log info " + std::string(OPTIKIN_SOURCE_DIR) + "/calib");
  EXPECT_EQ(folder.code, 2) << folder.out;
}

TEST(BagCli, EstimateReadsEachKindOfBagAsItsImportedFolder) {
  const std::string imported = Fresh("imported");
  const Result imp = RunOptikin("log import " + kBags + "rover.mcap --out " + imported);
  ASSERT_EQ(imp.code, 0) << imp.out;
  EXPECT_NE(imp.out.find("4 frames, reference/data.csv, camera.yaml"), std::string::npos)
      << imp.out;
  const std::string from_folder = Fresh("from_folder");
  ASSERT_EQ(
      RunOptikin("estimate " + imported + " --rover " + kRover + " --out " + from_folder).code, 0);
  const std::string want = Slurp(from_folder + "/states.csv");
  ASSERT_FALSE(want.empty());
  for (const std::string bag : {"rover.mcap", "rover.bag", "rover_db3"}) {
    const std::string out = Fresh("from_" + bag);
    const Result r = RunOptikin("estimate " + kBags + bag + " --rover " + kRover + " --out " + out);
    ASSERT_EQ(r.code, 0) << bag << r.out;
    EXPECT_EQ(Slurp(out + "/states.csv"), want) << bag;
  }
}

TEST(BagCli, ReplayComparesWithTheJointStatesThroughTheReferenceMap) {
  const std::string out = Fresh("replay");
  const Result r =
      RunOptikin("replay " + kBags + "rover.bag --rover " + kRover + " --reference-map " + kBags +
                 "rover_reference_map.yaml --no-plots" + " --methods joint --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("rear_steer"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(out + "/metrics.json"));
}

TEST(BagCli, MeasureAndBenchTakeABag) {
  const std::string out = Fresh("measure");
  const Result m = RunOptikin("measure " + kBags + "rover_db3 --rover " + kRover + " --out " + out);
  ASSERT_EQ(m.code, 0) << m.out;
  EXPECT_TRUE(fs::exists(out + "/measurements.jsonl")) << m.out;
  const Result b =
      RunOptikin("bench " + kBags + "rover.mcap --rover " + kRover + " --frames 4 --json");
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_NE(b.out.find("\"frames\""), std::string::npos) << b.out;
}

TEST(BagCli, CalibrateTakesABagAndSaysWhatItLacks) {
  // Four frames are too few to calibrate from; the bag is read, measured and named.
  const Result r =
      RunOptikin("calibrate " + kBags + "rover.bag --rover " + kRover + " --reference-map " +
                 kBags + "rover_reference_map.yaml --out " + Fresh("cal") + "/rover.yaml");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("rover.bag: frames: calibration needs at least 20 frames"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("4 of the 4 frames used have any"), std::string::npos) << r.out;
}

TEST(BagCli, ABagWithSeveralCamerasNamesThemAndAsksForOne) {
  const Result r =
      RunOptikin("estimate " + kBags + "encodings.mcap --rover " + kRover + " --out " + Fresh("x"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--image-topic"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("/enc/0_rgb8"), std::string::npos) << r.out;
  const Result no_rover = RunOptikin("estimate " + kBags + "rover.mcap --out " + Fresh("y"));
  EXPECT_EQ(no_rover.code, 2) << no_rover.out;
  EXPECT_NE(no_rover.out.find("is a bag, which holds no rover file"), std::string::npos)
      << no_rover.out;
}

}  // namespace optikin_bag_cli_test

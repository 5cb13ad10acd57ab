// Randomised worlds (`optikin synth --randomise SEED`): deterministic for a seed, different across
// seeds, valid rovers whose every joint some marker or wheel can place, files a user would write
// that read back as the world drawn, and a drive whose wheels start where the world says.
#include "optikin/sim/random_world.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "optikin/core/error.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/kinematics/tag_family.h"
#include "optikin/sim/synth.h"
#include "optikin/sim/trajectory.h"

namespace optikin::sim {
namespace {

namespace fs = std::filesystem;

std::string WorldDir(const std::string& name) {
  const std::string d =
      (fs::temp_directory_path() / ("optikin_world_" + std::to_string(getpid()) + "_" + name))
          .string();
  fs::remove_all(d);
  return d;
}

int CountTags(const kinematics::RoverModel& r) {
  int n = 0;
  for (const auto& l : r.links) n += int(l.tags.size());
  return n;
}

TEST(RandomWorld, TheSameSeedDrawsTheSameWorld) {
  const RandomWorld a = MakeRandomWorld(7), b = MakeRandomWorld(7);
  EXPECT_EQ(io::WriteRoverToString(a.rover, "camera.yaml"),
            io::WriteRoverToString(b.rover, "camera.yaml"));
  EXPECT_EQ(a.layout, b.layout);
  EXPECT_EQ(a.fps, b.fps);
  EXPECT_EQ(a.camera.width(), b.camera.width());
  EXPECT_EQ(a.render.sun_in_mount, b.render.sun_in_mount);
}

// Over many seeds: valid rovers, the ranges docs/synthetic-world.md states, the layouts drawn
// all occurring, and each axle's roll moving some marker (on the axle or its knuckles).
TEST(RandomWorld, SeedsDrawValidAndVariedWorlds) {
  std::set<std::string> layouts, responses, families;
  std::set<int> widths, fps;
  bool knuckles_only = false, stripe = false;
  for (std::uint64_t seed = 0; seed < 60; ++seed) {
    SCOPED_TRACE(seed);
    RandomWorld w = MakeRandomWorld(seed);
    EXPECT_EQ(w.rover.Finalize(), "");
    EXPECT_EQ(w.rover.num_states(), 10);
    EXPECT_GE(w.fps, 5);
    EXPECT_LE(w.fps, 20);
    EXPECT_TRUE(w.camera.response().specified);
    for (const char* side : {"front", "rear"}) {
      // Some link below the axle's roll joint carries markers.
      const int roll = w.rover.JointIndex(std::string(side) + "_axle_roll");
      ASSERT_GE(roll, 0);
      std::set<int> below = {w.rover.joint_child_link[std::size_t(roll)]};
      for (std::size_t j = 0; j < w.rover.joints.size(); ++j)
        if (below.count(w.rover.joint_parent_link[j])) below.insert(w.rover.joint_child_link[j]);
      bool seen = false;
      for (const int l : below) {
        const auto& link = w.rover.links[std::size_t(l)];
        seen = seen || !link.tags.empty() || !link.colour_markers.empty();
      }
      EXPECT_TRUE(seen) << side;
      const auto& axle = w.rover.links[std::size_t(w.rover.LinkIndex(std::string(side) + "_axle"))];
      knuckles_only = knuckles_only || (axle.tags.empty() && axle.colour_markers.empty());
    }
    // One family per rover (if it has tags), each tag printed as wide as the others.
    std::set<std::string> rover_families;
    std::set<long> printed_um;
    for (const auto& link : w.rover.links) {
      for (const auto& t : link.tags) {
        rover_families.insert(t.family);
        const kinematics::TagFamilyLayout* f = kinematics::FindTagFamily(t.family);
        ASSERT_NE(f, nullptr) << t.family;
        printed_um.insert(std::lround(kinematics::TagPrintedSize(*f, t.size) * 1e6));
      }
    }
    EXPECT_LE(rover_families.size(), 1u);
    EXPECT_LE(printed_um.size(), 1u);
    families.insert(rover_families.begin(), rover_families.end());
    const auto& wheel = w.rover.links[std::size_t(w.rover.LinkIndex("wheel_fl"))];
    ASSERT_TRUE(wheel.wheel.has_value());
    stripe = stripe || wheel.correction_markers[0].width >= wheel.wheel->width;
    EXPECT_NEAR(w.render.ground_z,
                w.rover.joints[std::size_t(w.rover.JointIndex("front_axle_height"))]
                        .parent_from_joint.t[2] -
                    wheel.wheel->radius,
                1e-12);
    layouts.insert(w.layout);
    responses.insert(camera::ResponseName(w.camera.response()).substr(0, 4));
    widths.insert(w.camera.width());
    fps.insert(int(w.fps));
    EXPECT_EQ(w.wheel_start.size(), 4u);
  }
  EXPECT_EQ(layouts.size(), 60u);
  EXPECT_EQ(responses, (std::set<std::string>{"gamm", "line", "srgb"}));
  EXPECT_GE(widths.size(), 4u);
  EXPECT_GE(fps.size(), 8u);
  EXPECT_TRUE(knuckles_only);
  EXPECT_TRUE(stripe);
  EXPECT_GE(families.size(), 7u) << "of libapriltag's nine families";
  EXPECT_TRUE(families.count("tag36h11") && families.count("tagStandard41h12"));
}

TEST(RandomWorld, TheDriveStartsTheWheelsWhereTheWorldSays) {
  const RandomWorld w = MakeRandomWorld(3);
  TrajectoryOptions o = PresetOptions("short", 1);
  o.wheel_start = w.wheel_start;
  const Trajectory t(w.rover, o);
  const std::vector<double> q = t.StateAt(0);
  for (const auto& [name, angle] : w.wheel_start)
    EXPECT_DOUBLE_EQ(q[std::size_t(w.rover.StateIndex(name))], angle) << name;
  o.wheel_start = {{"wheel_xx", 1.0}};
  EXPECT_THROW(Trajectory(w.rover, o), UsageError);
}

// The log's rover and camera files are the world's, read as any user's; the joint estimator
// takes the rover as it is.
TEST(RandomWorld, TheLogsFilesAreTheWorldDrawn) {
  SynthOptions o;
  o.preset = "short";
  o.duration_s = 0.4;
  o.randomise = 11;
  o.width = 320;
  o.height = 240;
  const std::string dir = WorldDir("files");
  const SynthResult r = Synthesize("", o, dir);
  const RandomWorld w = MakeRandomWorld(11, o.render);
  EXPECT_EQ(r.frames_written, int(0.4 * w.fps));
  const io::RoverSetup read = io::ReadRoverSetup(dir + "/rover.yaml");
  EXPECT_EQ(read.rover.name, w.rover.name);
  EXPECT_EQ(read.rover.state_names, w.rover.state_names);
  EXPECT_EQ(CountTags(read.rover), CountTags(w.rover));
  EXPECT_EQ(camera::ResponseName(read.camera.response()),
            camera::ResponseName(w.camera.response()));
  EXPECT_TRUE(read.camera.response().specified);
  EXPECT_EQ(read.camera.width(), 320);
  EXPECT_NO_THROW(estimate::JointEstimator est(read.rover));
  std::ifstream world(dir + "/truth/world.txt");
  std::stringstream ss;
  ss << world.rdbuf();
  EXPECT_NE(ss.str().find("layout " + w.layout), std::string::npos) << ss.str();
  fs::remove_all(dir);
  SynthOptions both = o;
  both.true_rover_file = "x.yaml";
  EXPECT_THROW(Synthesize("", both, WorldDir("both")), UsageError);
}

}  // namespace
}  // namespace optikin::sim

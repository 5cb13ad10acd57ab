// `Synthesize` end to end on a short, small log: the files a user records into, read back by the
// log reader; truth beside every frame; deterministic for a seed; perturbations in truth/.
#include "optikin/sim/synth.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <utility>
#include <vector>

#include "optikin/core/error.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"

namespace optikin::sim {
namespace {

namespace fs = std::filesystem;
const std::string kSynthRover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";

std::string Dir(const std::string& name) {
  const std::string d =
      (fs::temp_directory_path() / ("optikin_synth_" + std::to_string(getpid()) + "_" + name))
          .string();
  fs::remove_all(d);
  return d;
}

std::string Slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

SynthOptions Small() {
  SynthOptions o;
  o.preset = "short";
  o.duration_s = 0.5;
  o.fps = 10;
  o.width = 320;
  o.height = 256;
  return o;
}

TEST(Synthesize, RefusesNumbersThatMakeNoSenseBeforeWritingAnything) {
  const double nan = std::nan(""), inf = HUGE_VAL;
  const std::vector<std::pair<const char*, std::function<void(SynthOptions*)>>> bad = {
      {"--noise", [&](SynthOptions* o) { o->render.noise_sigma = nan; }},
      {"--noise", [&](SynthOptions* o) { o->render.noise_sigma = -1; }},
      {"--exposure-time", [&](SynthOptions* o) { o->exposure_time_s = inf; }},
      {"--lighting-variation", [&](SynthOptions* o) { o->lighting_variation = nan; }},
      {"--fps", [&](SynthOptions* o) { o->fps = inf; }},
      {"--frame-drop", [&](SynthOptions* o) { o->frame_drop_probability = nan; }},
      {"--duration", [&](SynthOptions* o) { o->duration_s = nan; }},
      {"--duration", [&](SynthOptions* o) { o->duration_s = -1; }},
      {"--width", [&](SynthOptions* o) { o->width = -5; }},
      {"--supersampling", [&](SynthOptions* o) { o->render.supersampling = 0; }},
      {"--threads", [&](SynthOptions* o) { o->threads = 0; }},
      {"--tag-family", [&](SynthOptions* o) { o->tag_family = "tag37h11"; }},
      {"--perturb-steer-deg",
       [&](SynthOptions* o) {
         o->perturbation = Perturbation();
         o->perturbation->steer_offset_deg = nan;
       }},
      {"--perturb-cam-rot-deg",
       [&](SynthOptions* o) {
         o->perturbation = Perturbation();
         o->perturbation->cam_rotation_deg.y() = nan;
       }},
      {"--perturb-cam-trans-mm", [&](SynthOptions* o) {
         o->perturbation = Perturbation();
         o->perturbation->cam_translation_mm.z() = inf;
       }}};
  const std::string d = Dir("bad");
  for (const auto& [option, spoil] : bad) {
    SynthOptions o = Small();
    spoil(&o);
    try {
      Synthesize(kSynthRover, o, d);
      ADD_FAILURE() << option << ": no error";
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find(option), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(d)) << option;
  }
}

TEST(Synthesize, AnotherTagFamilyIsPrintedAsWideWithTheSameIds) {
  const kinematics::RoverModel rover = io::ReadRoverSetup(kSynthRover).rover;
  const kinematics::RoverModel other = WithTagFamily(rover, "tagStandard41h12");
  kinematics::RoverModel check = other;
  EXPECT_EQ(check.Finalize(), "");
  int n = 0;
  for (std::size_t l = 0; l < rover.links.size(); ++l) {
    for (std::size_t i = 0; i < rover.links[l].tags.size(); ++i, ++n) {
      const kinematics::AprilTagMarker &a = rover.links[l].tags[i], &b = other.links[l].tags[i];
      EXPECT_EQ(b.family, "tagStandard41h12");
      EXPECT_EQ(b.id, a.id);
      // tag36h11's black square is 8 of 10 cells, tagStandard41h12's white one 5 of 9.
      EXPECT_NEAR(b.size, a.size * 10.0 / 8.0 * 5.0 / 9.0, 1e-15);
      EXPECT_TRUE((b.link_from_tag.t - a.link_from_tag.t).isZero(0));
    }
  }
  EXPECT_GT(n, 0);
  kinematics::RoverModel many = rover;
  many.links[0].tags.push_back(rover.links[1].tags.empty() ? kinematics::AprilTagMarker()
                                                           : rover.links[1].tags[0]);
  many.links[0].tags.back().id = 40;
  try {
    WithTagFamily(many, "tag16h5");
    ADD_FAILURE() << "no error";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("tag16h5 has ids 0 to 29"), std::string::npos) << e.what();
  }
}

TEST(Synthesize, WritesALogTheReaderAccepts) {
  const std::string d = Dir("basic");
  const SynthResult r = Synthesize(kSynthRover, Small(), d);
  EXPECT_EQ(r.frames_written, 5);
  const io::Log log = io::ReadLog(d);
  ASSERT_EQ(log.frames.size(), 5u);
  EXPECT_EQ(log.frames[1].timestamp_ns, 100000000);
  ASSERT_TRUE(log.truth && log.reference);
  EXPECT_EQ(log.truth->timestamps_ns.size(), 5u);
  EXPECT_EQ(log.truth->joints.size(), 10u);
  EXPECT_EQ(log.reference->joints, log.truth->joints);
  EXPECT_GT(log.reference->timestamps_ns.size(), 40u);  // 100 Hz over 0.5 s
  const Image im = io::ReadImage(log.ImagePath(2));
  EXPECT_EQ(im.width, 320);
  EXPECT_EQ(im.height, 256);
  // The recorded rover and camera load, and the camera is the rescaled one.
  const io::RoverSetup nominal = io::ReadRoverSetup(log.rover_file);
  EXPECT_EQ(nominal.camera.width(), 320);
  const io::RoverSetup truth = io::ReadRoverSetup(d + "/truth/rover.yaml");
  EXPECT_EQ(truth.rover.state_names, nominal.rover.state_names);
  // Refuses to write into a folder that already holds a log.
  EXPECT_THROW(Synthesize(kSynthRover, Small(), d), UsageError);
  fs::remove_all(d);
}

TEST(Synthesize, SameSeedSameFiles) {
  const std::string a = Dir("seed_a"), b = Dir("seed_b");
  SynthOptions o = Small();
  o.threads = 1;
  Synthesize(kSynthRover, o, a);
  o.threads = 2;  // the thread count must not change the result
  Synthesize(kSynthRover, o, b);
  for (const char* f : {"cam0/data.csv", "reference/data.csv", "truth/data.csv", "rover.yaml",
                        "cam0/data/300000000.png"})
    EXPECT_EQ(Slurp(a + "/" + f), Slurp(b + "/" + f)) << f;
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(Synthesize, CalibrationPresetRendersAPerturbedTruth) {
  const std::string d = Dir("calib");
  SynthOptions o = Small();
  o.preset = "calibration";
  Synthesize(kSynthRover, o, d);
  const kinematics::RoverModel nominal = io::ReadRover(d + "/rover.yaml");
  const kinematics::RoverModel truth = io::ReadRover(d + "/truth/rover.yaml");
  const auto& js = truth.joints[std::size_t(truth.JointIndex("front_steer"))];
  EXPECT_NEAR(RadToDeg(js.zero_offset), 2.0, 1e-9);
  EXPECT_NEAR(RadToDeg(truth.joints[std::size_t(truth.JointIndex("front_axle_roll"))].zero_offset),
              1.0, 1e-9);
  const Eigen::AngleAxisd delta(
      Mat3d(truth.cam_from_mount.R * nominal.cam_from_mount.R.transpose()));
  EXPECT_NEAR(RadToDeg(delta.angle()), std::sqrt(3.0), 0.01);  // 1 deg about each axis
  EXPECT_NEAR((truth.cam_from_mount.t - nominal.cam_from_mount.t).norm(), 0.005, 1e-9);
  EXPECT_EQ(nominal.joints[std::size_t(nominal.JointIndex("front_steer"))].zero_offset, 0.0);
  fs::remove_all(d);
}

TEST(Synthesize, JpegAndMotionBlurOptions) {
  const std::string d = Dir("jpeg");
  SynthOptions o = Small();
  o.jpeg = true;
  o.motion_blur_samples = 3;
  Synthesize(kSynthRover, o, d);
  const io::Log log = io::ReadLog(d);
  ASSERT_FALSE(log.frames.empty());
  EXPECT_EQ(log.frames[0].filename.substr(log.frames[0].filename.size() - 4), ".jpg");
  EXPECT_EQ(io::ReadImage(log.ImagePath(0)).width, 320);
  fs::remove_all(d);
  SynthOptions bad = Small();
  bad.motion_blur_samples = 0;
  EXPECT_THROW(Synthesize(kSynthRover, bad, Dir("bad")), UsageError);
  bad = Small();
  bad.fps = 0;
  EXPECT_THROW(Synthesize(kSynthRover, bad, Dir("bad")), UsageError);
}

TEST(Synthesize, DroppedFramesLeaveGapsAndNoTruth) {
  const std::string d = Dir("drops");
  SynthOptions o = Small();
  o.duration_s = 2.0;
  o.frame_drop_probability = 0.3;
  const SynthResult r = Synthesize(kSynthRover, o, d);
  EXPECT_EQ(r.frames_written + r.frames_dropped, 20);
  EXPECT_GT(r.frames_dropped, 0);
  const io::Log log = io::ReadLog(d);
  EXPECT_EQ(int(log.frames.size()), r.frames_written);
  EXPECT_EQ(int(log.truth->timestamps_ns.size()), r.frames_written);
  fs::remove_all(d);
}

}  // namespace
}  // namespace optikin::sim

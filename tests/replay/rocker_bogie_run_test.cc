// The rocker-bogie end to end: rendered over rocks, replayed with both methods, every frame
// estimated and every joint close to the truth, the joint method the closer on the knuckles.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "optikin/io/camera_io.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/states_io.h"
#include "optikin/replay/runner.h"
#include "optikin/sim/synth.h"

namespace optikin::replay {
namespace {

namespace fs = std::filesystem;

// Mean absolute error per state of a states file against the log's truth, over the frames
// estimated [rad]; sets *estimated to their count.
std::vector<double> MeanAbsError(const io::Log& log, const io::StatesTable& s, int* estimated) {
  const io::JointTable truth = io::ReadJointTable(log.dir + "/truth/data.csv");
  std::vector<double> sum(s.joints.size(), 0.0);
  *estimated = 0;
  for (std::size_t f = 0; f < s.timestamps_ns.size(); ++f) {
    if (s.status[f] != "ok" && s.status[f] != "initialised") continue;
    ++*estimated;
    const std::vector<double> q = io::InterpolateJoints(truth, s.joints, s.timestamps_ns[f]);
    for (std::size_t j = 0; j < s.joints.size(); ++j) sum[j] += std::abs(s.values[f][j] - q[j]);
  }
  for (double& x : sum) x /= std::max(1, *estimated);
  return sum;
}

TEST(RockerBogieRun, EveryJointIsEstimatedFromItsTags) {
  const std::string dir =
      (fs::temp_directory_path() / ("optikin_rocker_" + std::to_string(getpid()))).string();
  fs::remove_all(dir);
  sim::SynthOptions so;
  so.preset = "dataset1";
  so.fps = 8;
  so.duration_s = 1.5;
  sim::Synthesize(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rocker_bogie.yaml", so, dir + "/log");
  const io::Log log = io::ReadLog(dir + "/log");
  const io::RoverSetup setup = io::ReadRoverSetup(log.rover_file);
  RunOptions o;
  o.methods = {{"joint", dir + "/joint.csv", ""}, {"sequential", dir + "/sequential.csv", ""}};
  const RunResult run = RunLog(log, setup, o);
  EXPECT_EQ(run.skipped, 0);
  int nj = 0, ns = 0;
  const io::StatesTable joint = io::ReadStates(dir + "/joint.csv");
  const io::StatesTable seq = io::ReadStates(dir + "/sequential.csv");
  const std::vector<double> ej = MeanAbsError(log, joint, &nj);
  const std::vector<double> es = MeanAbsError(log, seq, &ns);
  EXPECT_EQ(nj, 12);
  EXPECT_EQ(ns, 12);
  for (std::size_t j = 0; j < joint.joints.size(); ++j) {
    const std::string& name = joint.joints[j];
    if (name.rfind("wheel_", 0) == 0) continue;  // their absolute angle waits for a marker
    EXPECT_LT(RadToDeg(ej[j]), 0.05) << name << " (joint)";
    EXPECT_LT(RadToDeg(es[j]), 0.5) << name << " (sequential)";
    if (name.rfind("steer_", 0) == 0) {
      EXPECT_LT(ej[j], es[j]) << name;
    }
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace optikin::replay

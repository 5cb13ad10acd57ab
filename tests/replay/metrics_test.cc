// Metrics of `optikin replay` on hand-made tables with known answers: interpolation, gaps,
// sensors at different rates, wheel wraps and whole turns, drift, coverage, the JSON schema.
#include "optikin/replay/metrics.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "optikin/core/error.h"
#include "optikin/io/log.h"
#include "optikin/io/states_io.h"

namespace optikin::replay {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("optikin_metrics_" + std::to_string(getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string p = (path_ / name).string();
    std::ofstream(p) << text;
    return p;
  }
  std::string path() const { return path_.string(); }

 private:
  fs::path path_;
};

const std::vector<JointInfo> kJoints = {
    {"roll", true, false}, {"height", false, false}, {"wheel", true, true}};

// A states.csv as `optikin estimate` writes it, from (t, roll, height, wheel, sigma) rows;
// NaN values give empty cells.
std::string StatesCsv(const std::vector<std::array<double, 5>>& rows) {
  std::string s = "#timestamp [ns],roll,roll_sigma,height,height_sigma,wheel,wheel_sigma,status\n";
  for (const auto& r : rows) {
    s += std::to_string((long long)r[0]);
    for (int j = 1; j <= 3; ++j) {
      if (std::isnan(r[std::size_t(j)])) {
        s += ",,";
      } else {
        char buf[64];
        std::snprintf(buf, sizeof buf, ",%.17g,%.17g", r[std::size_t(j)], r[4]);
        s += buf;
      }
    }
    s += std::isnan(r[1]) ? ",failed\n" : ",ok\n";
  }
  return s;
}

TEST(AlignReference, InterpolatesHoldsNothingBeyondTheEndsAndStopsAtGaps) {
  TempDir dir;
  // roll at 100 Hz with a 0.5 s dropout; height at 50 Hz (every other row); no wheel column.
  std::string csv = "#timestamp [ns],roll,height\n";
  for (int k = 0; k <= 200; ++k) {
    const long long t = k * 10'000'000LL;  // 10 ms
    const bool dropout = k > 50 && k < 100;
    csv += std::to_string(t) + "," + (dropout ? "" : std::to_string(0.001 * k)) + "," +
           (k % 2 == 0 ? std::to_string(0.01 * k) : "") + "\n";
  }
  const io::JointTable ref = io::ReadJointTable(dir.Write("ref.csv", csv));
  const std::vector<TimestampNs> t = {-5'000'000,    5'000'000,     15'000'000,   700'000'000,
                                      1'230'000'000, 2'000'000'000, 2'100'000'000};
  const auto a = AlignReference(ref, kJoints, t);
  ASSERT_EQ(a.size(), t.size());
  EXPECT_TRUE(std::isnan(a[0][0]));  // before the first reading
  EXPECT_NEAR(a[1][0], 0.0005, 1e-12);
  EXPECT_NEAR(a[2][0], 0.0015, 1e-12);
  EXPECT_TRUE(std::isnan(a[3][0])) << "inside the 0.5 s dropout";
  EXPECT_NEAR(a[4][0], 0.123, 1e-12);
  EXPECT_NEAR(a[5][0], 0.2, 1e-12);  // exactly on the last reading
  EXPECT_TRUE(std::isnan(a[6][0]));  // after the last
  // The 50 Hz sensor interpolates across its own (20 ms) period.
  EXPECT_NEAR(a[2][1], 0.015, 1e-12);
  EXPECT_NEAR(a[4][1], 1.23, 1e-12);
  for (const auto& row : a) EXPECT_TRUE(std::isnan(row[2])) << "no wheel column";
}

TEST(AlignReference, UnwrapsAWheelEncoderThatCountsModuloTwoPi) {
  TempDir dir;
  std::string csv = "#timestamp [ns],wheel\n";
  const double speed = 3.0;  // rad/s, read at 50 Hz
  for (int k = 0; k <= 250; ++k) {
    const double angle = std::fmod(speed * 0.02 * k, 2 * kPi);
    csv += std::to_string(k * 20'000'000LL) + "," + std::to_string(angle) + "\n";
  }
  const io::JointTable ref = io::ReadJointTable(dir.Write("ref.csv", csv));
  const auto a = AlignReference(ref, {{"wheel", true, true}}, {4'010'000'000, 4'990'000'000});
  EXPECT_NEAR(a[0][0], speed * 4.01, 1e-5);
  EXPECT_NEAR(a[1][0], speed * 4.99, 1e-5);
}

TEST(Compare, KnownErrorsGiveKnownFigures) {
  TempDir dir;
  // Errors: roll +0.01, -0.015, +0.03, (no estimate), +0.04 rad; sigma 0.01.
  const double n = kNaN;
  const io::StatesTable states =
      io::ReadStates(dir.Write("states.csv", StatesCsv({{0, 0.01, 0.1, 10 * kPi + 0.1, 0.01},
                                                        {1, -0.015, 0.1, 10 * kPi + 0.15, 0.01},
                                                        {2, 0.03, 0.1, 10 * kPi + 0.05, 0.01},
                                                        {3, n, n, n, 0.01},
                                                        {4, 0.04, 0.1, 10 * kPi + 0.3, 0.01}})));
  // The reference: zero roll, 0.1 m height but none at frame 2, wheel at 0 (its encoder counts
  // from zero: the estimate's five whole turns are not an error).
  std::vector<std::vector<double>> ref(5, {0.0, 0.1, 0.0});
  ref[2][1] = kNaN;
  const MethodMetrics m =
      Compare("joint", states, ref, {0.0, 0.0, 0.0}, kJoints, {1.0, 2.0, 3.0, 4.0, 100.0});
  EXPECT_EQ(m.frames, 5);
  EXPECT_EQ(m.frames_estimated, 4);
  const JointMetrics& roll = m.joints[0];
  EXPECT_EQ(roll.unit, "rad");
  EXPECT_EQ(roll.frames_compared, 4);
  EXPECT_NEAR(roll.mae, 0.095 / 4, 1e-12);
  EXPECT_NEAR(roll.rmse, std::sqrt((1 + 2.25 + 9 + 16) * 1e-4 / 4), 1e-12);
  EXPECT_NEAR(roll.bias, 0.065 / 4, 1e-12);
  EXPECT_NEAR(roll.max_abs, 0.04, 1e-12);
  EXPECT_NEAR(roll.coverage_2sigma, 0.5, 1e-12);  // |e| <= 0.02: two of four
  EXPECT_NEAR(roll.valid_fraction, 0.8, 1e-12);   // 4 of 5 frames with a reference
  EXPECT_TRUE(std::isnan(roll.max_drift));
  const JointMetrics& height = m.joints[1];
  EXPECT_EQ(height.unit, "m");
  EXPECT_EQ(height.frames_with_reference, 4);
  EXPECT_EQ(height.frames_compared, 3);
  EXPECT_NEAR(height.mae, 0, 1e-12);
  const JointMetrics& wheel = m.joints[2];
  EXPECT_NEAR(wheel.mae, (0.1 + 0.15 + 0.05 + 0.3) / 4, 1e-9);
  // Drift: the largest |error - error at the first compared frame| = |0.3 - 0.1|.
  EXPECT_NEAR(wheel.max_drift, 0.2, 1e-9);
  EXPECT_NEAR(m.errors[1][2], 0.15, 1e-9);
  EXPECT_TRUE(std::isnan(m.errors[3][0]));
  EXPECT_DOUBLE_EQ(m.median_ms_per_frame, 3.0);
  EXPECT_DOUBLE_EQ(m.p99_ms_per_frame, 100.0);
}

// A wheel whose angle is not known in its first frames (sd pi: no correction marker yet) has
// an error anywhere in a turn there; its whole turns are taken at its first frame with an sd
// under 0.1 rad, so a start near half a turn off does not count as a turn lost, and the drift
// counts from that frame.
TEST(Compare, AWheelsTurnsAreTakenWhenItsAngleIsFirstKnown) {
  TempDir dir;
  const double sd = kPi;
  // Frames 0-1: unknown, the estimate 3.13 rad below the truth (rounds to no turn); frame 2 on:
  // a marker put it on the branch a turn below, 0.01 rad off, then 0.03.
  std::string csv =
      "#timestamp [ns],roll,roll_sigma,height,height_sigma,wheel,wheel_sigma,status\n";
  const double est[] = {-3.13, -3.13, -2 * kPi + 0.01, -2 * kPi + 0.01, -2 * kPi + 0.03};
  for (int f = 0; f < 5; ++f) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%d,0,0.01,0.1,0.01,%.17g,%.17g,ok\n", f, est[f],
                  f < 2 ? sd : 0.01);
    csv += buf;
  }
  const io::StatesTable states = io::ReadStates(dir.Write("states.csv", csv));
  const std::vector<std::vector<double>> ref(5, {0.0, 0.1, 0.0});
  const MethodMetrics m = Compare("joint", states, ref, {0.0, 0.0, 0.0}, kJoints, {1, 1, 1, 1, 1});
  const JointMetrics& wheel = m.joints[2];
  EXPECT_NEAR(m.errors[2][2], 0.01, 1e-9);
  EXPECT_NEAR(m.errors[4][2], 0.03, 1e-9);
  EXPECT_NEAR(m.errors[0][2], 2 * kPi - 3.13, 1e-9);  // unknown then: a turn above it
  EXPECT_NEAR(wheel.max_drift, 0.02, 1e-9);
}

// The drift is how far a wheel's error wanders while its angle is known (sd under 0.1 rad):
// a first weak marker (sd 0.5 rad, 1 rad off) does not set the turn or the drift's start, and a
// frame the wheel went unobserved (sd 1 rad, 0.35 rad off) is the 2 sigma share's to judge, not
// the drift's; an error that wanders while the sd stays small is drift. (Worlds 13 and 12 of
// the randomised worlds, tools/bench/worlds_bench.py.)
TEST(Compare, AWheelsDriftCountsTheFramesThatClaimToKnowItsAngle) {
  TempDir dir;
  auto run = [&](const std::vector<std::pair<double, double>>& est_sd) {
    std::string csv =
        "#timestamp [ns],roll,roll_sigma,height,height_sigma,wheel,wheel_sigma,status\n";
    for (std::size_t f = 0; f < est_sd.size(); ++f) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%zu,0,0.01,0.1,0.01,%.17g,%.17g,ok\n", f, est_sd[f].first,
                    est_sd[f].second);
      csv += buf;
    }
    const io::StatesTable states = io::ReadStates(dir.Write("states.csv", csv));
    const std::vector<std::vector<double>> ref(est_sd.size(), {0.0, 0.1, 0.0});
    const std::vector<double> ms(est_sd.size(), 1.0);
    return Compare("joint", states, ref, {0.0, 0.0, 0.0}, kJoints, ms).joints[2];
  };
  // A weak first marker a radian off, then the angle a whole turn below and known.
  JointMetrics w = run({{kPi, kPi}, {1.0, 0.5}, {-2 * kPi, 0.004}, {-2 * kPi + 0.01, 0.003}});
  EXPECT_NEAR(w.max_drift, 0.01, 1e-9);
  // The MAE where known: the last two frames only (0 and 0.01 rad off), half of them.
  EXPECT_NEAR(w.mae_known, 0.005, 1e-9);
  EXPECT_NEAR(w.known_fraction, 0.5, 1e-9);
  EXPECT_GT(w.mae, 1.0);  // the unknown frames count in the MAE
  // Known, then a frame unobserved, then known again.
  w = run({{0.003, 0.002}, {-0.35, 1.0}, {0.001, 0.001}, {0.005, 0.003}});
  EXPECT_NEAR(w.max_drift, 0.002, 1e-9);
  EXPECT_NEAR(w.coverage_2sigma, 1.0, 1e-9);  // 0.35 within 2 x 1 rad
  EXPECT_NEAR(w.mae_known, 0.003, 1e-9);
  // Wandering with a small sd: drift, and outside 2 sigma.
  w = run({{0.003, 0.002}, {0.1, 0.005}, {0.2, 0.005}});
  EXPECT_NEAR(w.max_drift, 0.197, 1e-9);
  EXPECT_LT(w.coverage_2sigma, 0.5);
}

TEST(Compare, TheReferenceNoiseWidensTheTwoSigmaTest) {
  TempDir dir;
  const io::StatesTable states =
      io::ReadStates(dir.Write("states.csv", StatesCsv({{0, 0.03, 0.1, 0, 0.01}})));
  const std::vector<std::vector<double>> ref = {{0.0, 0.1, 0.0}};
  EXPECT_EQ(Compare("j", states, ref, {}, kJoints, {}).joints[0].coverage_2sigma, 0.0);
  // 2 sqrt(0.01^2 + 0.012^2) = 0.0312 > 0.03.
  EXPECT_EQ(Compare("j", states, ref, {0.012, 0, 0}, kJoints, {}).joints[0].coverage_2sigma, 1.0);
  EXPECT_TRUE(std::isnan(Compare("j", states, ref, {}, kJoints, {}).median_ms_per_frame));
}

TEST(Compare, AJointWithoutAnyReferenceHasNoFigures) {
  TempDir dir;
  const io::StatesTable states =
      io::ReadStates(dir.Write("states.csv", StatesCsv({{0, 0.03, 0.1, 0, 0.01}})));
  const std::vector<std::vector<double>> ref = {{kNaN, kNaN, kNaN}};
  const MethodMetrics m = Compare("j", states, ref, {}, kJoints, {});
  for (const JointMetrics& j : m.joints) {
    EXPECT_EQ(j.frames_compared, 0);
    EXPECT_TRUE(std::isnan(j.mae));
    EXPECT_TRUE(std::isnan(j.valid_fraction));
  }
}

TEST(Percentile, NearestRank) {
  EXPECT_DOUBLE_EQ(Percentile({5, 1, 4, 2, 3}, 50), 3);
  EXPECT_DOUBLE_EQ(Percentile({5, 1, 4, 2, 3}, 99), 5);
  EXPECT_DOUBLE_EQ(Percentile({5, 1, 4, 2, 3}, 0), 1);
  EXPECT_DOUBLE_EQ(Median({2, kNaN, 4}), 2);
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(MetricsJson, FollowsTheDocumentedSchema) {
  TempDir dir;
  const io::StatesTable states = io::ReadStates(
      dir.Write("states.csv", StatesCsv({{0, 0.01, 0.1, 0.2, 0.01}, {1, 0.02, 0.1, 0.3, 0.01}})));
  const std::vector<std::vector<double>> ref = {{0.0, 0.1, 0.0}, {0.0, kNaN, 0.0}};
  Report r;
  r.log = "some/log";
  r.reference = "reference/data.csv";
  r.frames = 2;
  r.frames_processed = 2;
  r.joints = kJoints;
  r.reference_sigma = {0.002, 0, 0};
  r.methods.push_back(Compare("joint", states, ref, r.reference_sigma, kJoints, {1.5, 2.5}));
  r.methods.push_back(Compare("sequential", states, ref, r.reference_sigma, kJoints, {}));
  const std::string path = dir.path() + "/metrics.json";
  WriteMetricsJson(path, r);
  std::ifstream f(path);
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["log"], "some/log");
  EXPECT_EQ(j["frames"], 2);
  EXPECT_EQ(j["interrupted"], false);
  EXPECT_DOUBLE_EQ(j["reference_sigma"]["roll"].get<double>(), 0.002);
  for (const char* method : {"joint", "sequential"}) {
    const nlohmann::json& m = j["methods"][method];
    EXPECT_EQ(m["frames_estimated"], 2) << method;
    for (const char* joint : {"roll", "height", "wheel"}) {
      const nlohmann::json& jj = m["joints"][joint];
      for (const char* key :
           {"unit", "mae", "rmse", "bias", "max_abs", "coverage_2sigma", "valid_fraction"})
        EXPECT_TRUE(jj.contains(key)) << method << " " << joint << " " << key;
    }
    EXPECT_EQ(m["joints"]["height"]["unit"], "m");
    EXPECT_TRUE(m["wheels"]["wheel"]["max_drift_rad"].is_number());
    EXPECT_FALSE(m["wheels"].contains("roll"));
    EXPECT_TRUE(m["timing"].contains("median_ms_per_frame"));
    EXPECT_TRUE(m["timing"].contains("p99_ms_per_frame"));
  }
  EXPECT_DOUBLE_EQ(j["methods"]["joint"]["timing"]["median_ms_per_frame"].get<double>(), 1.5);
  EXPECT_TRUE(j["methods"]["sequential"]["timing"]["median_ms_per_frame"].is_null());
  EXPECT_DOUBLE_EQ(j["methods"]["joint"]["joints"]["wheel"]["mae"].get<double>(), 0.25);
  EXPECT_FALSE(j.contains("truth"));
  EXPECT_FALSE(fs::exists(path + ".partial"));
}

TEST(ReferenceSensors, RoundTripAndClearErrors) {
  TempDir dir;
  const std::string path = dir.path() + "/sensors.yaml";
  io::WriteReferenceSensors(path, {{"roll", {0.0026, 100}}, {"wheel", {0.0004, 0}}});
  const auto sigma = io::ReadReferenceSigma(path);
  ASSERT_EQ(sigma.size(), 2u);
  EXPECT_DOUBLE_EQ(sigma.at("roll"), 0.0026);
  EXPECT_DOUBLE_EQ(sigma.at("wheel"), 0.0004);
  for (const std::string& bad : {std::string("sensors:\n  roll: {sigma: -1}\n"),
                                 std::string("sensors:\n  roll: {sigma: .nan}\n"),
                                 std::string("sensors:\n  roll: {rate_hz: 5}\n"),
                                 std::string("sensors:\n  roll: {sigma: x}\n")}) {
    const std::string p = dir.Write("bad.yaml", bad);
    try {
      io::ReadReferenceSigma(p);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("bad.yaml"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("sensors.roll"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace optikin::replay

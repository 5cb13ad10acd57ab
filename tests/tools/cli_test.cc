// The `optikin` command as a user runs it: exit codes and what it prints.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/states_io.h"
#include "run_optikin.h"

namespace {

namespace io = optikin::io;

using optikin_cli_testing::Result;
using optikin_cli_testing::RunOptikin;
using optikin_cli_testing::RunShell;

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

TEST(Cli, RoverImportWritesARoverFileFromAUrdfAndRefusesToOverwriteIt) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("optikin_cli_urdf_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string out = (dir / "rover.yaml").string();
  const std::string urdf = std::string(OPTIKIN_SOURCE_DIR) + "/data/urdf/";
  const std::string args = "rover import " + urdf + "default_rover.urdf --markers " + urdf +
                           "default_rover_markers.yaml --out " + out;
  Result r = RunOptikin(args);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("10 states, 4 tags, 8 colour markers, 4 wheels"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("warning: " + urdf + "default_rover.urdf: link 'wheel_fl': a cylinder"),
            std::string::npos)
      << r.out;
  // A rover file optikin reads, its camera found from where it was written.
  const io::RoverSetup setup = io::ReadRoverSetup(out);
  EXPECT_EQ(setup.rover.num_states(), 10);
  EXPECT_EQ(setup.camera.width(), 1280);
  r = RunOptikin(args);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("exists"), std::string::npos) << r.out;
  r = RunOptikin("rover import " + urdf + "default_rover.urdf --markers " + urdf +
                 "default_rover.urdf --out " + (dir / "x.yaml").string());
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.yaml"));
  std::filesystem::remove_all(dir);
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
  // Numbers that make no sense are refused before anything is written, NaN and inf included.
  // (Every option's range: Synthesize.RefusesNumbersThatMakeNoSense...; here the command line.)
  for (const char* bad : {"--noise nan", "--perturb-cam-rot-deg 1 nan 0", "--duration -1"}) {
    r = RunOptikin("synth --preset short --out " + out.string() + "_bad " + bad);
    EXPECT_EQ(r.code, 2) << bad << ": " << r.out;
    EXPECT_FALSE(std::filesystem::exists(out.string() + "_bad")) << bad;
  }
  r = RunOptikin("calibrate /nonexistent --out /tmp/never.yaml --frames -3");
  EXPECT_EQ(r.code, 2) << r.out;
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

// A log rendered by `optikin synth ARGS` into a fresh temporary folder, and an output folder
// beside it; both removed when the test ends.
struct RenderedLog {
  std::filesystem::path log, out;
  Result synth;
  RenderedLog(const std::string& name, const std::string& synth_args)
      : log(std::filesystem::temp_directory_path() /
            ("optikin_cli_" + name + "_" + std::to_string(getpid()))),
        out(log.string() + "_out") {
    std::filesystem::remove_all(log);
    std::filesystem::remove_all(out);
    synth = RunOptikin("synth " + synth_args + " --out " + log.string());
  }
  ~RenderedLog() {
    std::filesystem::remove_all(log);
    std::filesystem::remove_all(out);
  }
};

TEST(Cli, EstimateWritesOneRowPerFrameForBothMethods) {
  const RenderedLog rendered("estimate", "--preset short --duration 1.2 --fps 5");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  const auto& log = rendered.log;
  const auto& out = rendered.out;
  Result r;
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
  // A second run into the same folder: nothing of the first one's is left to mix with it.
  r = RunOptikin("estimate " + log.string() + " --out " + (out / "again").string() +
                 " --method both");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(out / "again" / "states_sequential.csv"));
  r = RunOptikin("estimate " + log.string() + " --out " + (out / "again").string() +
                 " --method joint");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out / "again" / "states_sequential.csv"));
  EXPECT_FALSE(std::filesystem::exists(out / "again" / "covariance_sequential.jsonl"));
  r = RunOptikin("estimate " + log.string() + " --out " + out.string() + " --method guess");
  EXPECT_EQ(r.code, 2) << r.out;
  r = RunOptikin("estimate " + log.string() + " --out " + out.string() + " --use tags,lasers");
  EXPECT_EQ(r.code, 2) << r.out;
}

// A randomised world whose front axle shows its roll, height and steering only through tags on
// its knuckles (seed 4): the sequential method cannot place it, so `--method both` runs the joint
// method alone and says why; `--method sequential` refuses it, naming the knuckle.
TEST(Cli, EstimateOfARoverTheSequentialMethodCannotPlaceRunsTheJointMethod) {
  const RenderedLog rendered(
      "knuckles", "--preset short --duration 0.6 --randomise 4 --width 480 --height 360");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  Result r = RunOptikin("estimate " + rendered.log.string() + " --out " + rendered.out.string() +
                        " --method both");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("running without the sequential method"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("wheel_fl_knuckle"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(rendered.out / "states.csv"));
  EXPECT_FALSE(std::filesystem::exists(rendered.out / "states_sequential.csv"));
  r = RunOptikin("estimate " + rendered.log.string() + " --out " + rendered.out.string() +
                 " --method sequential");
  EXPECT_EQ(r.code, 4) << r.out;
  EXPECT_NE(r.out.find("wheel_fl_knuckle"), std::string::npos) << r.out;
}

// A linear camera whose file says so, then the same log with the key removed: `camera response`
// tells linear from the frames either way, and `estimate` says it estimated the response and
// which one it used (docs/camera-formats.md, "A file that does not say").
TEST(Cli, ACameraFileWithoutAResponseGetsTheOneItsFramesShow) {
  const RenderedLog rendered("response", "--preset short --duration 0.6 --fps 5 --response linear");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  Result r = RunOptikin("camera response " + rendered.log.string() + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(j.at("camera_file_response"), "linear");
  EXPECT_EQ(j.at("response"), "linear") << r.out;
  EXPECT_TRUE(j.at("ok").get<bool>());
  EXPECT_GE(j.at("edges").get<int>(), 12);
  // The key removed: the log's commands estimate it.
  const std::filesystem::path cam = rendered.log / "camera.yaml";
  std::ifstream in(cam);
  std::string text, line;
  while (std::getline(in, line))
    if (line.rfind("response", 0) != 0) text += line + "\n";
  in.close();
  std::ofstream(cam) << text;
  r = RunOptikin("camera response " + rendered.log.string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("camera file: no response given"), std::string::npos) << r.out;
  r = RunOptikin("estimate " + rendered.log.string() + " --out " + rendered.out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("gives no response"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("using linear"), std::string::npos) << r.out;
  // A log without frames is an error naming it.
  r = RunOptikin("camera response /nonexistent_optikin_log");
  EXPECT_NE(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("/nonexistent_optikin_log"), std::string::npos) << r.out;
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

// Whether the Python that `optikin replay` plots with has matplotlib.
bool HaveMatplotlib() {
  const char* env = std::getenv("OPTIKIN_PYTHON");
  const std::string python = env ? env : "/usr/bin/python3";
  return std::system((python + " -c 'import matplotlib' >/dev/null 2>&1").c_str()) == 0;
}

nlohmann::json ReadJson(const std::filesystem::path& path) {
  std::ifstream f(path);
  return nlohmann::json::parse(f);
}

TEST(Cli, ReplayComparesBothMethodsWithTheReference) {
  const RenderedLog rendered("replay", "--preset short --duration 2.0 --fps 5");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  const auto& log = rendered.log;
  const auto& out = rendered.out;
  Result r;
  r = RunOptikin("replay " + log.string() + " --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("front_axle_roll"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("max drift"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Against the truth"), std::string::npos) << r.out;
  const nlohmann::json m = ReadJson(out / "metrics.json");
  EXPECT_EQ(m["frames"], 10);
  EXPECT_EQ(m["interrupted"], false);
  EXPECT_TRUE(m["reference_sigma"].contains("front_axle_roll"));
  // Offline, the joint method's wheels are smoothed by default, and the report says so.
  EXPECT_EQ(m["smoothing"]["states"], "wheels");
  EXPECT_EQ(m["smoothing"]["lag_frames"], 1000);
  for (const char* method : {"joint", "sequential"}) {
    const nlohmann::json& mm = m["methods"][method];
    EXPECT_EQ(mm["frames_estimated"], 10) << method;
    EXPECT_EQ(mm["joints"].size(), 10u) << method;
    EXPECT_EQ(mm["wheels"].size(), 4u) << method;
    EXPECT_EQ(mm["joints"]["front_axle_height"]["unit"], "m");
    EXPECT_EQ(mm["joints"]["front_steer"]["unit"], "rad");
    // Against the reference sensors (0.15 deg inclinometers): a few tenths of a degree at most.
    EXPECT_LT(mm["joints"]["front_axle_roll"]["mae"].get<double>(), 0.01) << method;
    EXPECT_GT(mm["joints"]["front_axle_roll"]["valid_fraction"].get<double>(), 0.99) << method;
    EXPECT_TRUE(mm["timing"]["median_ms_per_frame"].is_number()) << method;
    EXPECT_TRUE(m["truth"]["methods"][method]["joints"]["rear_steer"]["mae"].is_number());
    const auto states = io::ReadStates((out / method / "states.csv").string());
    EXPECT_EQ(states.timestamps_ns.size(), 10u);
    EXPECT_EQ(CountLines(out / method / "errors.csv"), 11) << "header and one row per frame";
  }
  EXPECT_TRUE(std::filesystem::exists(out / "table.txt"));
  if (HaveMatplotlib()) {
    for (const char* png :
         {"summary.png", "error_histograms.png", "front_axle_roll.png", "wheel_rr.png"})
      EXPECT_TRUE(std::filesystem::exists(out / "plots" / png)) << png << "\n" << r.out;
  } else {
    EXPECT_NE(r.out.find("no plots"), std::string::npos) << r.out;
  }
  // A second run into the same folder leaves nothing of the first one behind, and nothing but
  // what a replay writes is removed.
  std::ofstream(out / "notes.txt") << "mine";
  r = RunOptikin("replay " + log.string() + " --out " + out.string() +
                 " --methods joint --no-plots");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out / "sequential"));
  EXPECT_FALSE(std::filesystem::exists(out / "plots"));
  EXPECT_TRUE(std::filesystem::exists(out / "notes.txt"));
  EXPECT_EQ(ReadJson(out / "metrics.json")["methods"].size(), 1u);
  // A log without reference sensors or truth: a clear input error.
  std::filesystem::remove_all(log / "reference");
  std::filesystem::remove_all(log / "truth");
  r = RunOptikin("replay " + log.string() + " --out " + out.string());
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("reference/data.csv"), std::string::npos) << r.out;
  r = RunOptikin("replay " + log.string() + " --out " + out.string() + " --methods joint,guess");
  EXPECT_EQ(r.code, 2) << r.out;
}

// The camera index's lines after the header: (time stamp, file name).
std::vector<std::pair<std::string, std::string>> IndexRows(const std::filesystem::path& log) {
  std::ifstream in(log / "cam0" / "data.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::pair<std::string, std::string>> rows;
  while (std::getline(in, line))
    rows.emplace_back(line.substr(0, line.find(',')), line.substr(line.find(',') + 1));
  return rows;
}

// Rewrites the log's camera index as `frames` frames 0.2 s apart that show its images over and
// over (the estimates are nonsense; a run only has to take long enough to be stopped).
void LoopTheLog(const std::filesystem::path& log, int frames) {
  const auto rows = IndexRows(log);
  std::ofstream index(log / "cam0" / "data.csv");
  index << "#timestamp [ns],filename\n";
  for (int k = 0; k < frames; ++k)
    index << k * 200'000'000LL << ',' << rows[std::size_t(k) % rows.size()].second << '\n';
}

// `optikin replay LOG --out OUT --no-plots EXTRA...` in a child process, its output discarded.
pid_t StartReplay(const std::filesystem::path& log, const std::filesystem::path& out,
                  std::vector<std::string> extra = {}) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, STDOUT_FILENO);
    dup2(devnull, STDERR_FILENO);
    std::vector<std::string> args = {OPTIKIN_BINARY, "replay",     log.string(),
                                     "--out",        out.string(), "--no-plots"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(OPTIKIN_BINARY, argv.data());
    _exit(127);
  }
  return pid;
}

TEST(Cli, ReplayStopsCleanlyOnCtrlCAndKeepsWhatItComputed) {
  const RenderedLog rendered("sigint", "--preset short --duration 1.0 --fps 5");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  const auto& log = rendered.log;
  const auto& out = rendered.out;
  LoopTheLog(log, 2000);
  // Smoothed over 2 frames: rows reach the files while it runs, and the frames the smoother
  // holds when it stops are written too.
  const pid_t pid = StartReplay(log, out, {"--smooth-lag", "2"});
  ASSERT_GE(pid, 0);
  const auto partial = out / "joint" / "covariance.jsonl.partial";
  for (int i = 0; i < 1200 && !(std::filesystem::exists(partial) && CountLines(partial) >= 3); ++i)
    usleep(50'000);
  kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by the signal instead of stopping";
  EXPECT_EQ(WEXITSTATUS(status), 130);
  const nlohmann::json m = ReadJson(out / "metrics.json");
  EXPECT_EQ(m["interrupted"], true);
  const int processed = m["frames_processed"].get<int>();
  EXPECT_GE(processed, 3);
  EXPECT_LT(processed, 2000);
  const auto states = io::ReadStates((out / "joint" / "states.csv").string());
  EXPECT_EQ(int(states.timestamps_ns.size()), processed);
  EXPECT_FALSE(std::filesystem::exists(partial));
}

TEST(Cli, ReplayOfADamagedLogSkipsAndReportsExactlyTheDamagedFrames) {
  const RenderedLog rendered("damaged",
                             "--preset short --duration 2.0 --fps 5 --width 320 --height 256");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  const auto& log = rendered.log;
  const auto& out = rendered.out;
  const auto rows = IndexRows(log);
  ASSERT_EQ(rows.size(), 10u);
  // Frame 3's image deleted, frame 6's cut to half, the reference cut in the middle of a line.
  std::filesystem::remove(log / "cam0" / "data" / rows[3].second);
  const auto cut = log / "cam0" / "data" / rows[6].second;
  std::filesystem::resize_file(cut, std::filesystem::file_size(cut) / 2);
  const auto ref = log / "reference" / "data.csv";
  std::filesystem::resize_file(ref, std::filesystem::file_size(ref) - 7);
  Result r = RunOptikin("replay " + log.string() + " --out " + out.string() +
                        " --methods joint,sequential --no-plots");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("warning: " + ref.string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("no line end"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1 of 10 image file(s) missing"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2 frame(s) could not be read or measured (1 missing, 1 unreadable"),
            std::string::npos)
      << r.out;
  const nlohmann::json m = ReadJson(out / "metrics.json");
  EXPECT_EQ(m["frames"], 10);
  EXPECT_EQ(m["frames_processed"], 10);
  EXPECT_EQ(m["frames_skipped"], 2);
  ASSERT_EQ(m["skipped_frames"].size(), 2u);
  EXPECT_EQ(std::to_string(m["skipped_frames"][0]["timestamp_ns"].get<long long>()), rows[3].first);
  EXPECT_NE(m["skipped_frames"][0]["reason"].get<std::string>().find("missing"), std::string::npos);
  EXPECT_EQ(std::to_string(m["skipped_frames"][1]["timestamp_ns"].get<long long>()), rows[6].first);
  EXPECT_NE(m["skipped_frames"][1]["reason"].get<std::string>().find("cannot read the image"),
            std::string::npos);
  EXPECT_EQ(m["warnings"].size(), 2u);
  for (const char* method : {"joint", "sequential"}) {
    EXPECT_EQ(m["methods"][method]["frames_estimated"], 8) << method;
    const auto states = io::ReadStates((out / method / "states.csv").string());
    ASSERT_EQ(states.timestamps_ns.size(), 10u);
    for (std::size_t i = 0; i < 10; ++i) {
      const bool damaged = i == 3 || i == 6;
      EXPECT_EQ(states.status[i] == "failed", damaged) << method << " row " << i;
      EXPECT_EQ(std::isfinite(states.values[i][0]), !damaged) << method << " row " << i;
    }
  }
}

TEST(Cli, AKilledOrFullDiskReplayLeavesPartialFilesNeverCompleteLookingOnes) {
  const RenderedLog rendered("killed",
                             "--preset short --duration 1.0 --fps 5 --width 320 --height 256");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  const auto& log = rendered.log;
  const auto& out = rendered.out;
  LoopTheLog(log, 2000);
  // Killed (SIGKILL: no chance to tidy up): only .partial files, no states.csv. A lag of 2
  // frames: with the default 1000 the states reach the file only in the second half of the run,
  // and on a loaded machine the run could end before the file was seen growing.
  const pid_t pid = StartReplay(log, out, {"--methods", "joint", "--smooth-lag", "2"});
  ASSERT_GE(pid, 0);
  const auto partial = out / "joint" / "states.csv.partial";
  for (int i = 0; i < 1200 &&
                  !(std::filesystem::exists(partial) && std::filesystem::file_size(partial) > 2000);
       ++i)
    usleep(50'000);
  kill(pid, SIGKILL);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(std::filesystem::exists(partial));
  EXPECT_FALSE(std::filesystem::exists(out / "joint" / "states.csv"));
  EXPECT_FALSE(std::filesystem::exists(out / "metrics.json"));
  // The disk full after a few kB (a file size limit: writes fail with EFBIG): exit 5, the
  // message names the file, and again nothing that looks complete.
  const Result full = RunShell("bash -c \"trap '' XFSZ; ulimit -f 16; exec " +
                               std::string(OPTIKIN_BINARY) + " replay " + log.string() + " --out " +
                               out.string() + " --no-plots --methods joint\"");
  EXPECT_EQ(full.code, 5) << full.out;
  EXPECT_NE(full.out.find("cannot write"), std::string::npos) << full.out;
  EXPECT_NE(full.out.find("disk full?"), std::string::npos) << full.out;
  EXPECT_FALSE(std::filesystem::exists(out / "joint" / "states.csv"));
  EXPECT_FALSE(std::filesystem::exists(out / "metrics.json"));
}

TEST(Cli, BenchPrintsTheStagesAsOneJsonObject) {
  const RenderedLog rendered("bench",
                             "--preset short --duration 0.8 --fps 5 --width 640 --height 512");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  // (stdout is the object alone; stderr, merged here, may say how the camera's response was
  // found, docs/camera-formats.md)
  Result r = RunOptikin("bench " + rendered.log.string() + " --frames 4 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_NE(r.out.find('{'), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(j["frames"], 4);
  EXPECT_EQ(j["frame_size"], nlohmann::json::array({640, 512}));
  for (const char* s : {"decode", "predict", "apriltag", "colour", "treads", "correction", "flow",
                        "solve", "covariance"})
    EXPECT_GE(j["stages_ms"][s].get<double>(), 0) << s;
  EXPECT_GT(j["stages_ms"]["apriltag"].get<double>(), 0);
  EXPECT_GT(j["stages_ms"]["solve"].get<double>(), 0);
  for (const char* k : {"pipeline_ms_median", "fullframe_apriltag_ms_median", "fps_1thread",
                        "fps_2threads", "fps_from_files_1thread", "fps_from_files_2threads"})
    EXPECT_GT(j[k].get<double>(), 0) << k;
  EXPECT_TRUE(j["identical_results_2threads"].get<bool>());
  r = RunOptikin("bench " + rendered.log.string() + " --frames 1");
  EXPECT_EQ(r.code, 2) << r.out;
}

TEST(Cli, DemoRendersTheSampleOnceAndReplaysIt) {
  const auto out =
      std::filesystem::temp_directory_path() / ("optikin_cli_demo_" + std::to_string(getpid()));
  std::filesystem::remove_all(out);
  Result r = RunOptikin("demo --out " + out.string() + " --duration 1 --fps 5 --no-plots");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("rendering"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("front_axle_roll"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(out / "replay" / "metrics.json"));
  r = RunOptikin("demo --out " + out.string() + " --duration 1 --fps 5 --no-plots");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("cached"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("rendering"), std::string::npos) << r.out;
  std::filesystem::remove_all(out);
}

// Mean of (states - truth) for one joint over the frames with an estimate.
double MeanError(const io::StatesTable& states, const io::JointTable& truth,
                 const std::string& joint) {
  const auto js = std::find(states.joints.begin(), states.joints.end(), joint);
  const auto jt = std::find(truth.joints.begin(), truth.joints.end(), joint);
  double sum = 0;
  int n = 0;
  for (std::size_t r = 0; r < states.timestamps_ns.size(); ++r) {
    const double v = states.values[r][std::size_t(js - states.joints.begin())];
    for (std::size_t k = 0; k < truth.timestamps_ns.size(); ++k)
      if (truth.timestamps_ns[k] == states.timestamps_ns[r] && std::isfinite(v)) {
        sum += v - truth.rows[k][std::size_t(jt - truth.joints.begin())];
        ++n;
      }
  }
  return n ? sum / n : NAN;
}

TEST(Cli, CalibrateWritesARoverFileThatRemovesTheOffsets) {
  // A whole steering sweep of the calibration drive at 1.5 frames/s (60 frames), rendered
  // with the preset's perturbed truth (1 deg camera, 5 mm, 2 deg steering and 1 deg roll
  // offsets).
  const RenderedLog rendered("calibrate", "--preset calibration --duration 40 --fps 1.5");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  const std::string log = rendered.log.string(), out = rendered.out.string();
  const std::string file = out + "/calibrated/rover.yaml";
  Result r = RunOptikin("calibrate " + log + " --out " + file + " --save-measurements " + out +
                        "/m.jsonl");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("Against the truth"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("held: seen only together with camera.translation_z"), std::string::npos)
      << r.out;
  // The report.
  std::ifstream jf(file + ".report.json");
  ASSERT_TRUE(jf.good());
  const nlohmann::json j = nlohmann::json::parse(jf);
  EXPECT_EQ(j["frames_used"].get<int>(), 60);
  EXPECT_LT(j["residual_rms_whitened"]["after"].get<double>(),
            0.2 * j["residual_rms_whitened"]["before"].get<double>());
  ASSERT_EQ(j["parameters"].size(), 12u);
  for (const auto& p : j["parameters"]) {
    SCOPED_TRACE(p["name"].get<std::string>());
    for (const char* key :
         {"before", "after", "sigma", "sigma_fixed", "prior_sigma", "estimated", "truth"})
      EXPECT_TRUE(p.contains(key)) << key;
    if (!p["estimated"].get<bool>()) continue;
    EXPECT_GT(p["sigma"].get<double>(), 0);
    EXPECT_GT(p["sigma_fixed"].get<double>(), 0);
    EXPECT_LE(p["sigma_fixed"].get<double>(), p["sigma"].get<double>());
    EXPECT_LT(std::abs(p["error"].get<double>()), 5 * p["sigma"].get<double>());
  }
  EXPECT_EQ(j["held"].size(), 1u);
  EXPECT_NE(r.out.find("16 tag corners' fixed errors"), std::string::npos) << r.out;
  // Without the corners' fixed errors: the same estimate, each sigma the noise's alone.
  const std::string file0 = out + "/calibrated0/rover.yaml";
  Result r0 = RunOptikin("calibrate " + log + " --out " + file0 + " --measurements " + out +
                         "/m.jsonl --tag-corner-fixed-sigma 0");
  ASSERT_EQ(r0.code, 0) << r0.out;
  std::ifstream jf0(file0 + ".report.json");
  const nlohmann::json j0 = nlohmann::json::parse(jf0);
  ASSERT_EQ(j0["parameters"].size(), 12u);
  for (std::size_t i = 0; i < 12; ++i) {
    const auto &p = j["parameters"][i], &p0 = j0["parameters"][i];
    if (!p["estimated"].get<bool>()) continue;
    SCOPED_TRACE(p["name"].get<std::string>());
    EXPECT_EQ(p0["sigma_fixed"].get<double>(), 0);
    EXPECT_LT(p0["sigma"].get<double>(), p["sigma"].get<double>());
    EXPECT_NEAR(p0["after"].get<double>(), p["after"].get<double>(),
                1e-6 * std::max(1.0, std::abs(p["after"].get<double>())));
  }
  EXPECT_NE(RunOptikin("calibrate " + log + " --out " + file0 + " --measurements " + out +
                       "/m.jsonl --tag-corner-fixed-sigma -1")
                .code,
            0);
  EXPECT_TRUE(std::filesystem::exists(file + ".report.txt"));
  // The written file says where it came from, loads as is (its camera path resolves from its
  // own folder) ...
  std::ifstream rf(file);
  std::string first;
  std::getline(rf, first);
  EXPECT_EQ(first.rfind("# Calibrated by `optikin calibrate` from " + log, 0), 0u) << first;
  const optikin::io::RoverSetup calibrated = io::ReadRoverSetup(file);
  EXPECT_EQ(calibrated.rover.state_names.size(), 10u);
  // ... and gives the calibrated estimates: the 2 deg steering offset of the truth is gone
  // (estimated from what the calibration measured, so the images are measured once).
  r = RunOptikin("estimate " + log + " --rover " + file + " --out " + out +
                 "/calibrated_est --method joint --measurements " + out + "/m.jsonl");
  ASSERT_EQ(r.code, 0) << r.out;
  const io::JointTable truth = io::ReadJointTable(log + "/truth/data.csv");
  const double after =
      MeanError(io::ReadStates(out + "/calibrated_est/states.csv"), truth, "front_steer");
  EXPECT_LT(std::abs(after), 0.002) << after;  // < 0.1 deg
}

TEST(Cli, CalibrateRefusesALogTooShortToCalibrate) {
  // Five frames (rendered small: the command must refuse them whatever it sees in them).
  const RenderedLog rendered("calibrate_short",
                             "--preset calibration --duration 1 --fps 5 --width 320 --height 256");
  ASSERT_EQ(rendered.synth.code, 0) << rendered.synth.out;
  const Result r = RunOptikin("calibrate " + rendered.log.string() + " --out " +
                              rendered.out.string() + "/r.yaml");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find(rendered.log.string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("at least 20 frames"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(rendered.out.string() + "/r.yaml"));
  const Result bad = RunOptikin("calibrate " + rendered.log.string() + " --out " +
                                rendered.out.string() + "/r.yaml --hold camera.roll");
  EXPECT_EQ(bad.code, 2) << bad.out;
}

}  // namespace

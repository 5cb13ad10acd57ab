// Sub-commands of the `optikin` program. Each Register* adds its sub-command to the app; the
// callbacks throw optikin::Error, which main() turns into a message and an exit code.
#pragma once

#include <CLI/App.hpp>
#include <string>
#include <vector>

#include "optikin/core/error.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/measure/response_estimate.h"
#include "optikin/sim/synth.h"

namespace optikin::tools {

void RegisterCameraCommands(CLI::App& app);
void RegisterDemoCommand(CLI::App& app);
void RegisterSynthCommand(CLI::App& app);
void RegisterMeasureCommand(CLI::App& app);
void RegisterEstimateCommand(CLI::App& app);
void RegisterReplayCommand(CLI::App& app);
void RegisterCalibrateCommand(CLI::App& app);
void RegisterBenchCommand(CLI::App& app);
void RegisterRoverCommands(CLI::App& app);
void RegisterLogCommands(CLI::App& app);

// A rendered sample log in `dir` (`optikin demo`, `optikin bench`): rendered from `rover` with
// `synth` unless a complete one rendered from the same (stamped in dir/demo-stamp.txt) is there.
void EnsureSampleLog(const std::string& rover, const sim::SynthOptions& synth,
                     const std::string& dir, bool rerender);

// How a bag given in place of a log folder is read (bag/bag_log.h; docs/log-format.md, "Bags").
struct BagArgs {
  std::string image_topic, camera_info_topic, joint_states_topic, reference_map;
  std::string stamp = "header";  // or "receive"
};
void AddBagOptions(CLI::App* command, BagArgs* args);

// io::ReadLog for a folder, bag::ReadBagLog for a bag, and what either let pass (missing images,
// a table cut short, a damaged chunk) printed on stderr as `optikin: warning: ...`.
io::Log ReadLogWarning(const std::string& dir, const BagArgs& bag = {});

// The rover (and its camera) a command works with on `log`: `rover_file` or else the log's
// rover.yaml (a usage error when neither is there), its camera replaced by `camera_file` or else
// by the log's camera.yaml. `resolve_response`: a camera file without a response gets the one
// its frames show (ResolveResponse).
io::RoverSetup LoadRoverSetup(const io::Log& log, const std::string& rover_file,
                              const std::string& camera_file, bool resolve_response = true);

// How many frames, spread over a log, the response is estimated from at most.
constexpr int kResponseFrames = 24;
// The camera response that `max_frames` frames of `log` show (measure/response_estimate.h).
measure::ResponseEstimate EstimateLogResponse(const io::Log& log, const io::RoverSetup& setup,
                                              int max_frames);
// When the camera file (`camera_file`, for the message) says no response: the estimate from
// the log's frames is used when it could be made, and said on stderr either way.
void ResolveResponse(const io::Log& log, const std::string& camera_file, io::RoverSetup* setup);
// `optikin camera response LOG`.
void AddCameraResponseCommand(CLI::App* camera);

// The methods to run on `rover`: `methods` less the sequential one when it cannot place the rover
// and another method is asked for too (a warning on stderr says why); alone, it is refused with
// the UnsupportedError naming the joint.
std::vector<std::string> MethodsFor(const kinematics::RoverModel& rover,
                                    const std::vector<std::string>& methods);

// Offline smoothing of the joint method's estimates (estimate/smoother.h): which states, and
// over how many later frames. `optikin estimate` and `optikin replay` smooth the wheels.
struct SmoothArgs {
  std::string states = "wheels";
  std::size_t lag = 1000;
};
void AddSmoothOptions(CLI::App* command, SmoothArgs* args);

// `optikin replay`, also run by `optikin demo` (docs/replay.md).
struct ReplayRequest {
  std::string log, out, rover, camera, measurements;
  BagArgs bag;
  std::vector<std::string> methods = {"joint", "sequential"};
  bool plots = true;
  SmoothArgs smooth;
};
struct ReplaySummary {
  bool interrupted = false;
  std::string plot_error;  // why there are no plots; empty when they were drawn (or not asked)
};
ReplaySummary Replay(const ReplayRequest& request);

// A run stopped by Ctrl-C after writing what it had computed.
class Interrupted : public Error {
 public:
  Interrupted() : Error(ErrorCode::kInterrupted, "interrupted: the results so far are kept") {}
};

}  // namespace optikin::tools

// The camera's response for a log whose camera file does not give it (estimated from the log's
// frames, measure/response_estimate.h), and `optikin camera response LOG`, which prints that
// estimate for any log (docs/camera-formats.md, "The response").
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "optikin/camera/response.h"
#include "optikin/core/error.h"
#include "optikin/io/log.h"
#include "optikin/measure/response_estimate.h"

namespace optikin::tools {

measure::ResponseEstimate EstimateLogResponse(const io::Log& log, const io::RoverSetup& setup,
                                              int max_frames) {
  measure::ResponseEstimator estimator(setup.rover, setup.camera);
  std::vector<std::size_t> usable;
  for (std::size_t i = 0; i < log.frames.size(); ++i)
    if (!log.frames[i].missing) usable.push_back(i);
  const std::size_t n = std::min(usable.size(), std::size_t(std::max(1, max_frames)));
  // Frames spread over the log (light and pose differ), coarse to fine: the first, the middle,
  // the quarters, ... until the estimator has its edges.
  std::vector<std::size_t> order;
  std::vector<bool> taken(n, false);
  for (std::size_t step = n; step >= 1 && order.size() < n; step /= 2) {
    for (std::size_t k = 0; k < n; k += step)
      if (!taken[k]) {
        taken[k] = true;
        order.push_back(k);
      }
    if (step == 1) break;
  }
  for (const std::size_t k : order) {
    if (estimator.Enough()) break;
    const std::size_t i = usable[(k * usable.size()) / n];
    Image im;
    try {
      im = log.ReadFrame(i);
    } catch (const Error&) {
      continue;  // the run reports an unreadable frame where it meets it
    }
    estimator.Add(im);
  }
  return estimator.Estimate();
}

void ResolveResponse(const io::Log& log, const std::string& camera_file, io::RoverSetup* setup) {
  if (setup->camera.response().specified || log.frames.empty()) return;
  const measure::ResponseEstimate e = EstimateLogResponse(log, *setup, kResponseFrames);
  std::fprintf(stderr,
               "optikin: %s gives no response (say `response: ...` in it to skip this); from the "
               "log's frames: %s\n",
               camera_file.empty() ? "the camera file" : camera_file.c_str(), e.summary.c_str());
  if (e.ok) setup->camera.set_response(e.response);
}

namespace {

struct ResponseArgs {
  BagArgs bag;
  std::string log, rover, camera;
  int frames = kResponseFrames;
  bool json = false;
};

void RunResponse(const ResponseArgs& a) {
  const io::Log log = ReadLogWarning(a.log, a.bag);
  if (log.frames.empty()) throw InputError(log.dir, "cam0/data.csv", "at least one frame");
  io::RoverSetup setup = LoadRoverSetup(log, a.rover, a.camera, /*resolve_response=*/false);
  const measure::ResponseEstimate e = EstimateLogResponse(log, setup, a.frames);
  const camera::Response& file = setup.camera.response();
  if (a.json) {
    nlohmann::json j = {
        {"ok", e.ok},
        {"response", camera::ResponseName(e.response)},
        {"gamma", e.gamma},
        {"gamma_sigma", e.gamma_sigma},
        {"frames", e.frames},
        {"tags", e.tags},
        {"edges", e.edges},
        {"pixels", e.pixels},
        {"summary", e.summary},
        {"camera_file_response", file.specified ? camera::ResponseName(file) : std::string()}};
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("camera file: %s\n",
              file.specified ? camera::ResponseName(file).c_str() : "no response given");
  std::printf("estimated:   %s\n", e.summary.c_str());
  if (!e.ok) return;
  if (file.specified && camera::ResponseName(file) != camera::ResponseName(e.response))
    std::printf("warning: the frames do not look like the camera file's response\n");
}

}  // namespace

void AddCameraResponseCommand(CLI::App* camera) {
  auto a = std::make_shared<ResponseArgs>();
  CLI::App* c = camera->add_subcommand(
      "response", "Estimate a log's camera response (linear, sRGB, gamma) from its tags' edges");
  c->add_option("log", a->log, "Log folder or bag (.bag, .mcap, .db3)")->required();
  AddBagOptions(c, &a->bag);
  c->add_option("--rover", a->rover, "Rover file (default: the log's rover.yaml)");
  c->add_option("--camera", a->camera, "Camera file (default: the log's camera.yaml)");
  c->add_option("--frames", a->frames,
                "Frames to read at most, spread over the log (fewer once the tags' edges suffice)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  c->add_flag("--json", a->json, "Print one JSON object instead of text");
  c->callback([a] { RunResponse(*a); });
}

}  // namespace optikin::tools

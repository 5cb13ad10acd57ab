// `optikin synth`: render a synthetic log with known truth (docs/synthetic-world.md).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "commands.h"
#include "optikin/core/error.h"
#include "optikin/sim/synth.h"

namespace optikin::tools {
namespace {

struct SynthArgs {
  std::string out;
  std::string rover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";
  sim::SynthOptions opt;
  double duration = 0, noise = -1;
  int width = 0, height = 0;
  std::string response;
  std::vector<double> cam_rot_deg, cam_trans_mm;
  double steer_deg = 0, roll_deg = 0;
  bool perturb_given = false, no_perturb = false, no_shadows = false;
  bool duration_given = false, noise_given = false;
  std::uint64_t randomise = 0;
  bool randomise_given = false;
};

void Progress(int done, int total) {
  static const bool tty = isatty(STDERR_FILENO);
  const int step = std::max(1, total / 20);
  if (!tty && done % step != 0 && done != total) return;
  const int width = 30, filled = total > 0 ? done * width / total : width;
  std::fprintf(stderr, "%ssynth [%.*s%*s] %3d%% %d/%d frames%s", tty ? "\r" : "", filled,
               "##############################", width - filled, "",
               total ? 100 * done / total : 100, done, total, tty && done < total ? "" : "\n");
  std::fflush(stderr);
}

void Run(SynthArgs& a) {
  if (a.duration_given) a.opt.duration_s = a.duration;
  if (a.randomise_given) a.opt.randomise = a.randomise;
  if (a.width != 0) a.opt.width = a.width;
  if (a.height != 0) a.opt.height = a.height;
  if (a.noise_given) a.opt.render.noise_sigma = a.noise;
  if (a.no_shadows) a.opt.render.shadows = false;
  if (!a.response.empty()) {
    try {
      a.opt.response = camera::ParseResponse(a.response);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--response: ") + e.what());
    }
  }
  if (a.no_perturb || a.perturb_given) {
    sim::Perturbation p;
    if (a.cam_rot_deg.size() == 3)
      p.cam_rotation_deg = Vec3d(a.cam_rot_deg[0], a.cam_rot_deg[1], a.cam_rot_deg[2]);
    if (a.cam_trans_mm.size() == 3)
      p.cam_translation_mm = Vec3d(a.cam_trans_mm[0], a.cam_trans_mm[1], a.cam_trans_mm[2]);
    p.steer_offset_deg = a.steer_deg;
    p.roll_offset_deg = a.roll_deg;
    a.opt.perturbation = p;
  }
  if (a.opt.randomise)
    std::fprintf(stderr, "optikin synth: preset %s, seed %llu, random world %llu -> %s\n",
                 a.opt.preset.c_str(), static_cast<unsigned long long>(a.opt.seed),
                 static_cast<unsigned long long>(*a.opt.randomise), a.out.c_str());
  else
    std::fprintf(stderr, "optikin synth: preset %s, seed %llu, %.3g frames/s -> %s\n",
                 a.opt.preset.c_str(), static_cast<unsigned long long>(a.opt.seed), a.opt.fps,
                 a.out.c_str());
  const sim::SynthResult r = sim::Synthesize(a.rover, a.opt, a.out, Progress);
  std::printf("wrote %d frames (%d dropped) to %s in %.1f s (%.1f frames/s)\n", r.frames_written,
              r.frames_dropped, a.out.c_str(), r.seconds,
              (r.frames_written + r.frames_dropped) / std::max(1e-9, r.seconds));
}

}  // namespace

void RegisterSynthCommand(CLI::App& app) {
  auto a = std::make_shared<SynthArgs>();
  CLI::App* c = app.add_subcommand("synth", "Render a synthetic log of the rover with known truth");
  c->add_option("--preset", a->opt.preset, "short|dataset1|dataset2|dataset3|calibration")
      ->capture_default_str();
  c->add_option("--out", a->out, "Output log folder (new or empty)")->required();
  c->add_option("--seed", a->opt.seed, "Random seed (trajectory, textures, noise)")
      ->capture_default_str();
  c->add_option("--fps", a->opt.fps, "Frames per second (with --randomise: the world's)")
      ->capture_default_str()
      ->each([a](const std::string&) { a->opt.world_fps = false; });
  c->add_option("--randomise", a->randomise,
                "Draw a world from this seed instead of --rover: rover, marker layout, wheels, "
                "camera, light, noise, speed, wheel start angles and frame rate "
                "(docs/synthetic-world.md); the preset's drive")
      ->each([a](const std::string&) { a->randomise_given = true; });
  c->add_option("--duration", a->duration, "Duration [s] (default: the preset's)")
      ->each([a](const std::string&) { a->duration_given = true; });
  c->add_option("--width", a->width, "Image width [px] (camera rescaled)");
  c->add_option("--height", a->height, "Image height [px] (camera rescaled)");
  c->add_option("--rover", a->rover, "Nominal rover file, recorded with the log")
      ->capture_default_str();
  c->add_option("--true-rover", a->opt.true_rover_file,
                "Render with this rover (and its camera) instead");
  c->add_option("--perturb-cam-rot-deg", a->cam_rot_deg,
                "True cam_from_mount rotation offset about x y z [deg]")
      ->expected(3)
      ->each([a](const std::string&) { a->perturb_given = true; });
  c->add_option("--perturb-cam-trans-mm", a->cam_trans_mm,
                "True cam_from_mount translation offset x y z [mm]")
      ->expected(3)
      ->each([a](const std::string&) { a->perturb_given = true; });
  c->add_option("--perturb-steer-deg", a->steer_deg, "True steering zero offset [deg]")
      ->each([a](const std::string&) { a->perturb_given = true; });
  c->add_option("--perturb-roll-deg", a->roll_deg, "True axle roll zero offset [deg]")
      ->each([a](const std::string&) { a->perturb_given = true; });
  c->add_flag("--no-perturb", a->no_perturb,
              "Render with the nominal model (calibration preset included)");
  c->add_flag("--jpeg", a->opt.jpeg, "Write JPEG (quality 95) instead of PNG");
  c->add_option("--noise", a->noise, "Sensor noise sigma [8-bit DN] (default 1.5)")
      ->each([a](const std::string&) { a->noise_given = true; });
  c->add_flag("--no-shadows", a->no_shadows, "No cast shadows");
  c->add_option("--response", a->response,
                "The camera's response: linear, srgb or \"gamma G\" (rendered with, and written "
                "to the log's camera files; default: the camera file's, gamma 2.2 if none)");
  c->add_option("--tag-family", a->opt.tag_family,
                "Print the rover's tags in this libapriltag family instead (as wide as before, "
                "same ids): tag36h11, tagStandard41h12, tag25h9, ... (docs/rover-model.md)");
  c->add_option("--supersampling", a->opt.render.supersampling, "Samples per axis on edge pixels")
      ->capture_default_str();
  c->add_option("--motion-blur", a->opt.motion_blur_samples, "Sub-frames per frame (1: off)")
      ->capture_default_str();
  c->add_option("--exposure-time", a->opt.exposure_time_s, "Exposure the motion blur spans [s]")
      ->capture_default_str();
  c->add_option("--lighting-variation", a->opt.lighting_variation, "Relative exposure drift")
      ->capture_default_str();
  c->add_option("--frame-drop", a->opt.frame_drop_probability,
                "Probability that a frame is dropped")
      ->capture_default_str();
  c->add_option("--threads", a->opt.threads, "Rendering threads")->capture_default_str();
  c->callback([a] { Run(*a); });
}

}  // namespace optikin::tools

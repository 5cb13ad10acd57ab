// `optikin rover import`: a rover file from a URDF and a markers file (docs/rover-model.md,
// "From a URDF").
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.h"
#include "optikin/io/rover_io.h"
#include "optikin/io/urdf_import.h"

namespace optikin::tools {
namespace {

struct ImportArgs {
  std::string urdf, markers, out;
  bool force = false;
};

void RunImport(const ImportArgs& a) {
  if (!a.force && std::filesystem::exists(a.out))
    throw UsageError(a.out + ": exists; choose another --out or pass --force");
  const io::UrdfImport im = io::ImportUrdf(a.urdf, a.markers);
  for (const std::string& w : im.warnings)
    std::fprintf(stderr, "optikin: warning: %s\n", w.c_str());
  // The camera file named from where the rover file will be.
  const std::filesystem::path out_dir = std::filesystem::absolute(a.out).parent_path();
  const std::string camera =
      std::filesystem::absolute(im.rover.camera_file).lexically_relative(out_dir).string();
  io::WriteRover(im.rover, a.out, camera.empty() ? im.rover.camera_file : camera);
  int tags = 0, markers = 0, wheels = 0;
  for (const kinematics::Link& l : im.rover.links) {
    tags += int(l.tags.size());
    markers += int(l.colour_markers.size());
    wheels += l.wheel ? 1 : 0;
  }
  std::printf("wrote %s: %zu links, %zu joints, %d states, %d tags, %d colour markers, %d wheels\n",
              a.out.c_str(), im.rover.links.size(), im.rover.joints.size(), im.rover.num_states(),
              tags, markers, wheels);
}

}  // namespace

void RegisterRoverCommands(CLI::App& app) {
  CLI::App* rover = app.add_subcommand("rover", "Rover model files: import a URDF");
  rover->require_subcommand(1);
  auto a = std::make_shared<ImportArgs>();
  CLI::App* c = rover->add_subcommand(
      "import", "A rover file from a URDF and a markers file (camera link, state, markers)");
  c->add_option("urdf", a->urdf, "The robot's URDF")->required();
  c->add_option("--markers", a->markers,
                "What the URDF cannot say: camera, camera_link, state, Ackermann joints, "
                "markers by link (docs/rover-model.md)")
      ->required();
  c->add_option("--out", a->out, "The rover file to write")->required();
  c->add_flag("--force", a->force, "Overwrite --out if it exists");
  c->callback([a] { RunImport(*a); });
}

}  // namespace optikin::tools

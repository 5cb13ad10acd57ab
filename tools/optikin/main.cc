// optikin: optical kinematic state estimation for rovers. `optikin --help` lists the commands.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "commands.h"
#include "optikin/core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"optikin " OPTIKIN_VERSION
               ": a rover's kinematic state from one downward-facing fisheye camera"};
  app.require_subcommand(1);
  app.set_version_flag("--version", OPTIKIN_VERSION);
  optikin::tools::RegisterCameraCommands(app);
  optikin::tools::RegisterDemoCommand(app);
  optikin::tools::RegisterSynthCommand(app);
  optikin::tools::RegisterMeasureCommand(app);
  optikin::tools::RegisterEstimateCommand(app);
  optikin::tools::RegisterReplayCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(optikin::ErrorCode::kUsage);
  } catch (const optikin::Error& e) {
    std::cerr << "optikin: error: " << e.what() << "\n";
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::cerr << "optikin: internal error: " << e.what() << "\n";
    return static_cast<int>(optikin::ErrorCode::kInternal);
  }
  return 0;
}

// optikin: optical kinematic state estimation for rovers. `optikin --help` lists the commands.
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "commands.h"
#include "optikin/core/error.h"

int main(int argc, char** argv) {
  // Frame-sized buffers (a decoded 1280 x 1024 image is 3.9 MB) come and go every frame. Above
  // glibc's mmap threshold each one is a fresh mapping whose pages fault in again, frame after
  // frame: reading a PNG of dataset3 took 54 ms in `optikin replay` against 22 ms with the
  // buffers kept in the heap. So keep them there (up to 32 MiB, glibc's ceiling) and give
  // memory back only when 128 MiB are free at the top of the heap.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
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
  optikin::tools::RegisterCalibrateCommand(app);
  optikin::tools::RegisterBenchCommand(app);
  optikin::tools::RegisterRoverCommands(app);
  optikin::tools::RegisterLogCommands(app);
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

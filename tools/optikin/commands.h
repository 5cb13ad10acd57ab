// Sub-commands of the `optikin` program. Each Register* adds its sub-command to the app; the
// callbacks throw optikin::Error, which main() turns into a message and an exit code.
#pragma once

#include <CLI/App.hpp>

namespace optikin::tools {

void RegisterCameraCommands(CLI::App& app);
void RegisterDemoCommand(CLI::App& app);
void RegisterSynthCommand(CLI::App& app);
void RegisterMeasureCommand(CLI::App& app);
void RegisterEstimateCommand(CLI::App& app);

}  // namespace optikin::tools

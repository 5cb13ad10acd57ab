# The `optikin` command-line program.
find_package(CLI11 REQUIRED)
add_executable(optikin_cli optikin/main.cc optikin/camera_commands.cc optikin/demo.cc
                           optikin/synth_command.cc optikin/measure_command.cc
                           optikin/estimate_command.cc optikin/replay_command.cc
                           optikin/calibrate_command.cc optikin/bench_command.cc
                           optikin/response_command.cc optikin/rover_commands.cc
                           optikin/log_commands.cc)
set_target_properties(optikin_cli PROPERTIES OUTPUT_NAME optikin
                                             RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(optikin_cli PRIVATE optikin::optikin CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(optikin_cli PRIVATE OPTIKIN_VERSION="${PROJECT_VERSION}"
                                               OPTIKIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
optikin_target_defaults(optikin_cli)
if(OPTIKIN_SANITIZE)
  target_compile_options(optikin_cli PRIVATE -O0)  # the command's glue; the libraries keep -O1
endif()

if(OPTIKIN_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

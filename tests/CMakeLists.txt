find_package(GTest REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d)
include(GoogleTest)

# optikin_add_test(name sources... [LIBS libs...]): one gtest executable, its tests registered
# with CTest one by one.
function(optikin_add_test name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE optikin::optikin GTest::gtest_main GTest::gmock ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE OPTIKIN_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                             OPTIKIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             OPTIKIN_BINARY="$<TARGET_FILE:optikin_cli>")
  optikin_target_defaults(${name})
  if(OPTIKIN_SANITIZE)
    # Under the sanitizers the tests' own code compiles at -O0 (a third less compile time); the
    # library code they drive keeps the build's -O1.
    target_compile_options(${name} PRIVATE -O0)
  endif()
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_BINARY_DIR} DISCOVERY_MODE PRE_TEST)
endfunction()

# Longest translation units first, the longest split in two (measured under the sanitizers:
# camera 77 s, estimate 45 s, cli 28 s, ...): make starts them first and the two cores finish
# together. The calibration solver's tests share the estimator's binary (one link fewer).
optikin_add_test(optikin_camera_test
  camera/camera_models_test.cc
  camera/camera_test.cc
  camera/response_test.cc
  camera/sphere_test.cc)
set_source_files_properties(camera/camera_models_test.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

optikin_add_test(optikin_estimate_test estimate/estimate_test.cc estimate/kinematics_jacobian_test.cc
  estimate/wheel_anchors_test.cc
  estimate/marker_layouts_test.cc estimate/consistency_test.cc estimate/wheel_consensus_test.cc
  estimate/smoother_test.cc estimate/rocker_bogie_costs_test.cc
  calibrate/calibrator_test.cc)
set_source_files_properties(calibrate/calibrator_test.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# (wheel_consensus_test tests a header of the estimator's own, src/estimate/wheel_consensus.h)
target_include_directories(optikin_estimate_test PRIVATE ${PROJECT_SOURCE_DIR}/src)

optikin_add_test(optikin_cli_test tools/cli_test.cc tools/bag_cli_test.cc LIBS nlohmann_json::nlohmann_json)
add_dependencies(optikin_cli_test optikin_cli)

optikin_add_test(optikin_measure_test measure/tags_test.cc measure/colour_markers_test.cc
  measure/correction_markers_test.cc measure/wheel_flow_test.cc measure/measurer_test.cc
  measure/components_test.cc measure/morphology_test.cc measure/grid_map_test.cc
  measure/views_test.cc measure/occlusion_test.cc measure/tag_edges_test.cc
  measure/good_features_test.cc measure/tread_test.cc measure/response_estimate_test.cc
  measure/tag_families_test.cc
  LIBS ${OpenCV_LIBS} apriltag::apriltag apriltag::apriltag-utils)
# (all but the first five test the kinds' own headers, in src/measure/)
target_include_directories(optikin_measure_test PRIVATE ${PROJECT_SOURCE_DIR}/src)

optikin_add_test(optikin_io_test
  io/camera_io_test.cc
  io/camera_io_errors_test.cc
  io/log_test.cc
  io/png_test.cc
  io/results_io_test.cc
  io/urdf_import_test.cc
  LIBS ${OpenCV_LIBS} PkgConfig::LIBDEFLATE)

optikin_add_test(optikin_kinematics_test kinematics/rover_model_test.cc)

optikin_add_test(optikin_bag_test bag/bag_test.cc)

optikin_add_test(optikin_replay_test replay/metrics_test.cc replay/pipeline_test.cc replay/runner_test.cc
  replay/rocker_bogie_run_test.cc
  LIBS nlohmann_json::nlohmann_json)

optikin_add_test(optikin_sim_test sim/renderer_test.cc sim/trajectory_test.cc sim/synth_test.cc
  sim/random_world_test.cc sim/rocker_bogie_test.cc
  LIBS apriltag::apriltag apriltag::apriltag-utils)
target_include_directories(optikin_sim_test PRIVATE ${PROJECT_SOURCE_DIR}/src)

optikin_add_test(optikin_camera_opencv_test
  camera/kannala_brandt_opencv_test.cc
  LIBS ${OpenCV_LIBS})

# The fuzz targets over their corpus and past crashes (libFuzzer itself: tools/fuzz.sh).
add_subdirectory(fuzz)

# Google Benchmark targets: figures, not pass/fail. Run with tools/bench.sh or directly.
find_package(benchmark REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d imgproc)
add_executable(optikin_camera_bench camera_bench.cc)
target_link_libraries(optikin_camera_bench PRIVATE optikin::optikin benchmark::benchmark
                                                   ${OpenCV_LIBS})
target_include_directories(optikin_camera_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
optikin_target_defaults(optikin_camera_bench)

add_executable(optikin_render_bench render_bench.cc)
target_link_libraries(optikin_render_bench PRIVATE optikin::optikin benchmark::benchmark)
target_compile_definitions(optikin_render_bench PRIVATE OPTIKIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
optikin_target_defaults(optikin_render_bench)

add_executable(optikin_measure_bench measure_bench.cc)
target_link_libraries(optikin_measure_bench PRIVATE optikin::optikin benchmark::benchmark
                                                    ${OpenCV_LIBS})
# (it also times a header of the measurer's own, src/measure/morphology.h)
target_include_directories(optikin_measure_bench PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(optikin_measure_bench PRIVATE OPTIKIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
optikin_target_defaults(optikin_measure_bench)

add_executable(optikin_estimate_bench estimate_bench.cc)
target_link_libraries(optikin_estimate_bench PRIVATE optikin::optikin benchmark::benchmark)
target_include_directories(optikin_estimate_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(optikin_estimate_bench PRIVATE OPTIKIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
optikin_target_defaults(optikin_estimate_bench)

# Not a benchmark: checks the image layer's covariances against a synthetic log's truth.
add_executable(optikin_measurement_chi2 measurement_chi2.cc)
target_link_libraries(optikin_measurement_chi2 PRIVATE optikin::optikin)
optikin_target_defaults(optikin_measurement_chi2)

add_executable(optikin_pipeline_bench pipeline_bench.cc)
target_link_libraries(optikin_pipeline_bench PRIVATE optikin::optikin benchmark::benchmark)
target_compile_definitions(optikin_pipeline_bench PRIVATE OPTIKIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
optikin_target_defaults(optikin_pipeline_bench)

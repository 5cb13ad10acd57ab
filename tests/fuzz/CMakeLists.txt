# The fuzz targets (docs/development.md, "Fuzzing"): one per family of parsers, each a
# LLVMFuzzerTestOneInput over optikin's io layer only (no solvers; OpenCV's PNG reading for the
# png target's comparison; the bag readers for mcap, ros1 and rosbag2).
#   OPTIKIN_FUZZ=ON (clang, tools/fuzz.sh): linked with libFuzzer to search for crashing inputs.
#   otherwise (the test suite): linked with replay_main.cc and run over the seed corpus and the
#   inputs that once crashed them, in the Release and the sanitizer builds alike.
set(OPTIKIN_FUZZ_TARGETS camera rover urdf log_tables results png mcap ros1 rosbag2)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)

foreach(t IN LISTS OPTIKIN_FUZZ_TARGETS)
  if(OPTIKIN_FUZZ)
    add_executable(optikin_fuzz_${t} ${t}_fuzz.cc)
    target_link_options(optikin_fuzz_${t} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(optikin_fuzz_${t} ${t}_fuzz.cc replay_main.cc)
    set(_inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
      list(APPEND _inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    endif()
    add_test(NAME Fuzz.${t}CorpusAndRegressions COMMAND optikin_fuzz_${t} ${_inputs})
  endif()
  target_link_libraries(optikin_fuzz_${t} PRIVATE optikin_io optikin_camera optikin_kinematics
                                                  optikin_core)
  if(t STREQUAL "mcap" OR t STREQUAL "ros1" OR t STREQUAL "rosbag2")
    target_link_libraries(optikin_fuzz_${t} PRIVATE optikin_bag)
  endif()
  if(t STREQUAL "png")
    target_link_libraries(optikin_fuzz_${t} PRIVATE ${OpenCV_LIBS} PkgConfig::LIBDEFLATE)
  endif()
  optikin_target_defaults(optikin_fuzz_${t})
  list(APPEND _optikin_fuzz_executables optikin_fuzz_${t})
endforeach()
add_custom_target(optikin_fuzzers DEPENDS ${_optikin_fuzz_executables})

# Compiler settings applied to optikin's own targets only (never global flags).
add_library(optikin_warnings INTERFACE)
target_compile_options(optikin_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                  -Wnon-virtual-dtor -Wno-unused-parameter)
# No errno from the math library (nothing here reads it): sqrt becomes one instruction and loops
# over it vectorise (the flow's corner scores, docs/measurements.md). Results are unchanged.
target_compile_options(optikin_warnings INTERFACE -fno-math-errno)
if(OPTIKIN_WERROR)
  target_compile_options(optikin_warnings INTERFACE -Werror)
endif()

# Unity builds (tools/build.sh turns them on: a third less compile time for the test suite):
# inside a unity file GCC sees the anonymous-namespace types of each included .cc as if they came
# from a header and warns about classes that use them; that is what the anonymous namespace is
# for here, so not a warning.
if(CMAKE_UNITY_BUILD AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(optikin_warnings INTERFACE -Wno-subobject-linkage)
endif()

if(OPTIKIN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "OPTIKIN_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
  endif()
  if(NOT OPTIKIN_SANITIZE)
    set(OPTIKIN_SANITIZE "address,undefined")
  endif()
  # Coverage feedback for libFuzzer in every optikin translation unit; the targets link
  # -fsanitize=fuzzer (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

if(OPTIKIN_SANITIZE)
  string(REPLACE "," ";" _optikin_sanitizers "${OPTIKIN_SANITIZE}")
  foreach(_s IN LISTS _optikin_sanitizers)
    if(NOT _s MATCHES "^(address|undefined|leak|thread)$")
      message(FATAL_ERROR "OPTIKIN_SANITIZE: unknown sanitizer '${_s}'")
    endif()
  endforeach()
  add_compile_options(-fsanitize=${OPTIKIN_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${OPTIKIN_SANITIZE})
  # Eigen stops trusting malloc's alignment when it sees __SANITIZE_ADDRESS__ and then frees with
  # its own offset scheme, while the (uninstrumented) Ceres library allocates plainly: Eigen
  # objects made inside Ceres and freed here (ceres::GradientChecker::ProbeResults) crash. glibc
  # malloc is 16-byte aligned on x86-64, all Eigen asks for here, so say so.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  # GCC's flow analysis reports false maybe-uninitialized warnings in instrumented code (seen in
  # libstdc++'s std::function and Eigen): keep them as warnings there, not errors.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(optikin_warnings INTERFACE -Wno-error=maybe-uninitialized)
  endif()
endif()

if(OPTIKIN_CLANG_TIDY)
  find_program(OPTIKIN_CLANG_TIDY_EXE NAMES clang-tidy clang-tidy-14 REQUIRED)
  set(OPTIKIN_CLANG_TIDY_COMMAND ${OPTIKIN_CLANG_TIDY_EXE})
endif()

# optikin_target_defaults(target): warnings and clang-tidy for one of optikin's own targets.
function(optikin_target_defaults target)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:optikin_warnings>)
  if(OPTIKIN_CLANG_TIDY)
    set_target_properties(${target} PROPERTIES CXX_CLANG_TIDY "${OPTIKIN_CLANG_TIDY_COMMAND}")
  endif()
endfunction()

cmake_minimum_required(VERSION 3.22)
project(optikin VERSION 0.1.0 LANGUAGES CXX)

# Layers, bottom to top; each is one target and depends only on those before it:
#   core -> camera -> kinematics -> io -> tools (the `optikin` command)
# The umbrella target optikin::optikin links them all.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set_property(GLOBAL PROPERTY GLOBAL_DEPENDS_NO_CYCLES ON)
# Static libraries need not wait for the libraries they link to before compiling: the layers'
# translation units build side by side on every core (only links wait).
set(CMAKE_OPTIMIZE_DEPENDENCIES ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OPTIKIN_BUILD_TESTS "Build the test suite" ON)
option(OPTIKIN_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(OPTIKIN_WERROR "Treat compiler warnings as errors" OFF)
option(OPTIKIN_CLANG_TIDY "Run clang-tidy on optikin's sources while compiling" OFF)
set(OPTIKIN_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(OPTIKIN_FUZZ "Build the libFuzzer targets (clang; with address,undefined sanitizers)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/tools/cmake)
include(OptikinOptions)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(apriltag 3 REQUIRED CONFIG)
find_package(Threads REQUIRED)

add_subdirectory(src)
add_subdirectory(tools)

if(OPTIKIN_FUZZ)
  # The libFuzzer build (tools/fuzz.sh): the fuzz targets and the io layer they drive, nothing
  # else is built.
  add_subdirectory(tests/fuzz)
elseif(OPTIKIN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(OptikinInstall)

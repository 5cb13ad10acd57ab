# A downstream project using the installed optikin package (tools/check-install.sh builds it).
cmake_minimum_required(VERSION 3.22)
project(optikin_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(optikin 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE optikin::optikin)

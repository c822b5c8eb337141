# The libtorch (C++) baseline of the learner update: a standalone project, deliberately NOT added to
# the root CMakeLists, so neither the normal build nor CI needs libtorch. perf/baselines/compare_update.sh
# builds it; by hand:
#   cmake -S perf/baselines/libtorch -B build-libtorch -DCMAKE_BUILD_TYPE=Release && cmake --build build-libtorch -j1
cmake_minimum_required(VERSION 3.18)
project(hsac_libtorch_baseline LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# Debian 12: apt-get install libtorch-dev (TorchConfig.cmake in /usr/lib/x86_64-linux-gnu/cmake/Torch)
find_package(Torch REQUIRED)

if(NOT DEFINED CMAKE_COMPILE_WARNING_AS_ERROR)
  set(CMAKE_COMPILE_WARNING_AS_ERROR ON)  # warning-free with g++ 12; -DCMAKE_COMPILE_WARNING_AS_ERROR=OFF relaxes it
endif()

add_executable(torch_update torch_update.cpp)
# Imported targets' include directories are SYSTEM, so -Wall -Wextra apply to our file only.
target_link_libraries(torch_update PRIVATE torch ${CMAKE_DL_LIBS})
target_compile_options(torch_update PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion)

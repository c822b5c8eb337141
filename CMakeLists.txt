cmake_minimum_required(VERSION 3.24)
project(hsac VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(HSAC_SIMD "xsimd kernels (OFF routes every kernel to its scalar _ref twin)" ON)
set(HSAC_ARCH "native" CACHE STRING "value passed to -march")
set(HSAC_SANITIZE "" CACHE STRING "empty, address,undefined or thread")
option(HSAC_BUILD_TESTS "build the Catch2 tests" ${PROJECT_IS_TOP_LEVEL})
option(HSAC_BUILD_PERF "build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
# MPI sweeps (dist/): on when Debian's OpenMPI (libopenmpi-dev) is found; the README's two commands
# never need it
set(MPI_CXX_SKIP_MPICXX ON)  # the C API from C++; no deprecated C++ bindings
find_package(MPI COMPONENTS CXX QUIET)
option(HSAC_MPI "MPI sweeps over ranks (dist/; needs libopenmpi-dev)" ${MPI_CXX_FOUND})
if(HSAC_MPI AND NOT MPI_CXX_FOUND)
    message(FATAL_ERROR "HSAC_MPI=ON but no MPI was found: install libopenmpi-dev, or configure with -DHSAC_MPI=OFF")
endif()

# only explicit fma contracts: scalar references and env ports are then bit-reproducible
add_compile_options(-ffp-contract=off)
if(HSAC_ARCH)
    add_compile_options(-march=${HSAC_ARCH})
endif()
# sanitizers before any add_subdirectory so every target is instrumented
if(HSAC_SANITIZE)
    add_compile_options(-fsanitize=${HSAC_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
    add_link_options(-fsanitize=${HSAC_SANITIZE})
    if(HSAC_SANITIZE MATCHES "undefined")
        # oneTBB's flow graph keeps tasks in type-erased storage whose vtables live in libtbb, which
        # UBSan's vptr check cannot see through (a false "invalid vptr" on every graph task)
        add_compile_options(-fno-sanitize=vptr)
        add_link_options(-fno-sanitize=vptr)
    endif()
endif()

find_package(xtl REQUIRED)   # Debian's xsimd target links a bare xtl: find it first
find_package(xsimd REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(box2d REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)

add_library(hsac_warnings INTERFACE)
target_compile_options(hsac_warnings INTERFACE
    -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wdouble-promotion
    -Wold-style-cast -Wcast-align -Wnon-virtual-dtor -Wmissing-declarations -Wimplicit-fallthrough -Wvla
    # gcc 12 false positives: _mm512_undefined_ps inside inlined intrinsics; designated-style option tables
    -Wno-maybe-uninitialized -Wno-missing-field-initializers)
add_library(hsac_tests_warnings INTERFACE)
target_compile_options(hsac_tests_warnings INTERFACE
    -Wall -Wextra -Wpedantic -Wshadow -Wno-sign-conversion -Wold-style-cast -Wnon-virtual-dtor -Wvla
    -Wno-maybe-uninitialized -Wno-missing-field-initializers)

add_subdirectory(kernels)
add_subdirectory(nn)
add_subdirectory(rl)
add_subdirectory(run)
add_subdirectory(dist)
add_subdirectory(research)
add_subdirectory(envs)
include(GNUInstallDirs)
add_subdirectory(capi)
add_subdirectory(export)
add_subdirectory(perf/baselines)   # always built: `hsac bench` compares against them
if(HSAC_BUILD_PERF)
    find_package(benchmark REQUIRED)
    add_subdirectory(perf)
endif()
add_subdirectory(apps)
if(HSAC_BUILD_TESTS)
    enable_testing()
    find_package(Catch2 REQUIRED)
    add_subdirectory(tests)
endif()

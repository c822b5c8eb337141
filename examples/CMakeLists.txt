# A game loop that runs a trained hsac policy through the installed C API:
#   cmake -S examples -B build-example -DCMAKE_PREFIX_PATH=<hsac's install prefix> && cmake --build build-example
cmake_minimum_required(VERSION 3.24)
project(hsac_examples LANGUAGES C)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
find_package(hsac 0.1 CONFIG REQUIRED)
add_executable(game_loop game_loop.c)
target_compile_options(game_loop PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(game_loop PRIVATE hsac::policy hsac::env)

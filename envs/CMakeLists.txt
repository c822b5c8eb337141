# hsac::envs — Platform, Goal, Pendulum and the lander behind one batched interface (issue 5).
# No TBB here (the caller parallelises over step_range slices) and no kernels/nn/rl headers.
find_package(OpenSSL REQUIRED)  # libcrypto's SHA-512 for gym's hash seeding
add_library(hsac_envs STATIC
    combo.cpp
    drive.cpp
    goal.cpp
    hfo.cpp
    lunar.cpp
    pendulum.cpp
    platform.cpp
    reference.cpp
    registry.cpp
    rollout.cpp
    rng.cpp
    spec.cpp
    walker.cpp
)
add_library(hsac::envs ALIAS hsac_envs)
target_include_directories(hsac_envs PUBLIC ${PROJECT_SOURCE_DIR})
# Box2D 2.4.1 for the lander and the walker (specs/box2d.md); private: no Box2D type appears in an envs/ header
target_link_libraries(hsac_envs PRIVATE OpenSSL::Crypto box2d::box2d hsac_warnings)
# errno from libm is never read: sqrt becomes one instruction; IEEE results are unchanged (no fast-math)
target_compile_options(hsac_envs PRIVATE -fno-math-errno)
# GCC 12's SLP vectoriser fuses a vector multiply with the add/sub pair after it (vfmaddsub) in spite
# of -ffp-contract=off: the drive car's position update was fused until 93893e5 changed the code
# around it, and the car's bits changed with it (Box2D issue #1086 is the same bug on RISC-V). Off for
# drive, whose trainings must not change with unrelated edits: the bits of -O0, the same instruction
# count (callgrind). tests/envs/no_fused.sh keeps drive and platform free of fused instructions
set_source_files_properties(drive.cpp PROPERTIES COMPILE_OPTIONS -fno-tree-slp-vectorize)

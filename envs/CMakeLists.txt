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

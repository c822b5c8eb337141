# hsac::envs — Platform, Goal and Pendulum behind one batched interface (issue 5).
# No TBB here (the caller parallelises over step_range slices) and no kernels/nn/rl headers.
find_package(OpenSSL REQUIRED)  # libcrypto's SHA-512 for gym's hash seeding
add_library(hsac_envs STATIC
    combo.cpp
    goal.cpp
    pendulum.cpp
    platform.cpp
    reference.cpp
    registry.cpp
    rng.cpp
    spec.cpp
)
add_library(hsac::envs ALIAS hsac_envs)
target_include_directories(hsac_envs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_envs PRIVATE OpenSSL::Crypto hsac_warnings)
# errno from libm is never read: sqrt becomes one instruction; IEEE results are unchanged (no fast-math)
target_compile_options(hsac_envs PRIVATE -fno-math-errno)

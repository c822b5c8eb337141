# hsac::nn — networks composed from kernels (issue 3): arenas, MLPs, action spaces, policies, critics.
add_library(hsac_nn STATIC
    arena.cpp
    mlp.cpp
    mlp_bf16.cpp
    action_space.cpp
    policy.cpp
    critic.cpp
    blob.cpp
    policy_file.cpp
)
add_library(hsac::nn ALIAS hsac_nn)
target_include_directories(hsac_nn PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_nn PUBLIC hsac::kernels PRIVATE Eigen3::Eigen hsac_warnings)
# gcc 12 false positive: Eigen's avx512 packet code inlines _mm512_undefined_* (self-initialised on purpose)
set_source_files_properties(mlp.cpp PROPERTIES COMPILE_OPTIONS -Wno-uninitialized)

add_library(hsac_kernels STATIC
    dense.cpp
    dense_bf16.cpp
    dense_ref.cpp
    optim.cpp
    optim_ref.cpp
    categorical.cpp
    categorical_ref.cpp
    squashed_gaussian.cpp
    squashed_gaussian_ref.cpp
    radial_flow.cpp
    radial_flow_ref.cpp
)
add_library(hsac::kernels ALIAS hsac_kernels)
target_include_directories(hsac_kernels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_kernels PRIVATE xsimd hsac_warnings)
target_compile_definitions(hsac_kernels PRIVATE HSAC_SIMD=$<BOOL:${HSAC_SIMD}>)
# gcc 12 false positive: xsimd's avx512 exp/log/tanh and the unpack intrinsics of simd::transpose16 inline
# _mm512_undefined_* (self-initialised on purpose)
set_source_files_properties(categorical.cpp squashed_gaussian.cpp radial_flow.cpp dense.cpp dense_bf16.cpp
                            PROPERTIES COMPILE_OPTIONS -Wno-uninitialized)

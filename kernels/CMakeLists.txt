add_library(hsac_kernels STATIC
    dense.cpp
    dense_ref.cpp
    optim.cpp
    optim_ref.cpp
)
add_library(hsac::kernels ALIAS hsac_kernels)
target_include_directories(hsac_kernels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_kernels PRIVATE xsimd hsac_warnings)
target_compile_definitions(hsac_kernels PRIVATE HSAC_SIMD=$<BOOL:${HSAC_SIMD}>)

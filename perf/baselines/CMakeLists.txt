# baselines for the dense benchmarks (Eigen, OpenBLAS, libxsmm); linked by perf/ and apps/ only
add_library(hsac_baselines STATIC dense_baselines.cpp peak.cpp timing.cpp)
target_include_directories(hsac_baselines PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_baselines PRIVATE xsimd Eigen3::Eigen PkgConfig::OPENBLAS /usr/lib/libxsmm.a
                      ${CMAKE_DL_LIBS} Threads::Threads)

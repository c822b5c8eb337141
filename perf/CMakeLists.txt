# Google Benchmark harnesses; ctest runs them only under the perf-smoke label with a tiny min time
add_executable(perf_kernels perf_kernels.cpp perf_main.cpp)
target_include_directories(perf_kernels PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(perf_kernels PRIVATE hsac::kernels hsac_baselines benchmark::benchmark hsac_tests_warnings)
add_test(NAME perf_kernels_smoke COMMAND perf_kernels --benchmark_min_time=0.001 --benchmark_filter=256/256/256)
set_tests_properties(perf_kernels_smoke PROPERTIES LABELS perf-smoke)

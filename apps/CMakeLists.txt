# everything but main() is a library, so tests can link the apps' file, config and plot code
add_library(hsac_app STATIC
    cli.cpp
    cmd_train.cpp
    cmd_eval.cpp
    policy_eval.cpp
    run_select.cpp
    cmd_sweep.cpp
    curves.cpp
    run_wiring.cpp
    env_adapter.cpp
    train_config.cpp
    cmd_bench.cpp
    bench_dense.cpp
    bench_env.cpp
    bench_mpi.cpp
    bench_act.cpp
    bench_update.cpp
    cmd_replay.cpp
    cmd_rollout.cpp
    cmd_toy.cpp
    svg.cpp
    plot.cpp
    plot_trace.cpp
    plot_compare.cpp
    cmd_plot.cpp
)
target_include_directories(hsac_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_app PUBLIC hsac::rl hsac::run hsac::dist hsac::research hsac::envs hsac_baselines TBB::tbb nlohmann_json::nlohmann_json
                      PRIVATE hsac_warnings)

add_executable(hsac main.cpp)
target_link_libraries(hsac PRIVATE hsac_app hsac_warnings)
# bench act times the C API itself; export writes ONNX
target_link_libraries(hsac_app PUBLIC hsac::policy hsac::export)
set_target_properties(hsac PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS hsac RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

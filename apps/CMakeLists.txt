add_executable(hsac
    main.cpp
    cli.cpp
    cmd_bench.cpp
    bench_dense.cpp
    bench_env.cpp
    cmd_replay.cpp
)
target_include_directories(hsac PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac PRIVATE hsac::rl hsac::envs hsac_baselines TBB::tbb nlohmann_json::nlohmann_json hsac_warnings)

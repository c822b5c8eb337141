# hsac::run — the run library (DESIGN.md §2): run directories and their files (atomic writes, the
# lock), the one CSV reader, checkpoints, metrics.csv and summary.json, sweep planning and statistics.
# Below apps/, above rl/; never includes envs/ (the layering test checks it).
add_library(hsac_run STATIC
    checkpoint.cpp
    csv.cpp
    dir_lock.cpp
    files.cpp
    metrics.cpp
    summary.cpp
    sweep_plan.cpp
    sweep_pool.cpp
    sweep_report.cpp
    sweep_stats.cpp
)
add_library(hsac::run ALIAS hsac_run)
target_include_directories(hsac_run PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_run PUBLIC hsac::rl nlohmann_json::nlohmann_json PRIVATE hsac_warnings)

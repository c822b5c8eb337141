# hsac::rl — Hybrid SAC learner, replay ring, policy snapshot, trainer graph (issues 4, 6).
# rl never includes envs/ headers (the layering test checks it).
add_library(hsac_rl STATIC
    acting.cpp
    collapse_monitor.cpp
    config_range.cpp
    episode_book.cpp
    evaluate.cpp
    learner.cpp
    losses.cpp
    policy_snapshot.cpp
    priority_tree.cpp
    replay_ring.cpp
    staging.cpp
    trainer.cpp
)
add_library(hsac::rl ALIAS hsac_rl)
target_include_directories(hsac_rl PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_rl PUBLIC hsac::nn TBB::tbb PRIVATE hsac_warnings)

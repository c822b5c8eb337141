# hsac::rl — Hybrid SAC learner, replay ring, trainer graph (issues 4, 6).
add_library(hsac_rl INTERFACE)
add_library(hsac::rl ALIAS hsac_rl)
target_link_libraries(hsac_rl INTERFACE hsac::nn)

# hsac::envs — batched environments (issue 5).
add_library(hsac_envs INTERFACE)
add_library(hsac::envs ALIAS hsac_envs)

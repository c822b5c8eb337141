include(Catch)

# Catch2's main is its whole implementation (about a minute to compile, two under ASan): compiled
# once and linked into every test binary instead of once per binary
add_library(hsac_catch_main OBJECT support/main.cpp)
target_link_libraries(hsac_catch_main PUBLIC Catch2::Catch2 PRIVATE hsac_tests_warnings)
target_include_directories(hsac_catch_main PRIVATE ${PROJECT_SOURCE_DIR})

add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
# the checker itself must catch an upward include (a test that cannot fail proves nothing): the
# fixture has one in kernels/, a core layer using research/ (rl/bad.h) and research/ reaching up into
# apps/ (research/bad.h); the test passes only when all three are reported
add_test(NAME layering_detects_violation
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/layering_fixture -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
set_tests_properties(layering_detects_violation PROPERTIES PASS_REGULAR_EXPRESSION
    "kernels/bad.h: kernels may not include nn/.*rl/bad.h: rl may not include research/.*research/bad.h: research may not include apps/")

add_executable(test_kernels
    kernels/test_dense.cpp
    kernels/test_dense_bf16.cpp
    kernels/test_optim.cpp
    kernels/test_categorical.cpp
    kernels/test_squashed_gaussian.cpp
    kernels/test_radial_flow.cpp
)
target_link_libraries(test_kernels PRIVATE hsac_catch_main hsac::kernels Catch2::Catch2 Eigen3::Eigen hsac_tests_warnings)
target_include_directories(test_kernels PRIVATE ${PROJECT_SOURCE_DIR})
# tests of the SIMD kernels' exact arithmetic (their bits, not only their accuracy) run where it is built
target_compile_definitions(test_kernels PRIVATE HSAC_SIMD=$<BOOL:${HSAC_SIMD}>)
catch_discover_tests(test_kernels TEST_PREFIX "kernels/")

add_executable(test_nn
    nn/test_arena.cpp
    nn/test_mlp.cpp
    nn/test_mlp_bf16.cpp
    nn/test_action_space.cpp
    nn/test_policy.cpp
    nn/test_critic.cpp
    nn/test_policy_file.cpp
)
target_link_libraries(test_nn PRIVATE hsac_catch_main hsac::nn Catch2::Catch2 hsac_tests_warnings)
target_include_directories(test_nn PRIVATE ${PROJECT_SOURCE_DIR})
catch_discover_tests(test_nn TEST_PREFIX "nn/")

add_executable(test_rl
    rl/test_concurrency.cpp
    rl/test_learner.cpp
    rl/test_losses.cpp
    rl/test_policy_snapshot.cpp
    rl/test_priority_replay.cpp
    rl/test_replay_columns.cpp
    rl/test_staging.cpp
    rl/test_replay_ring.cpp
    rl/test_rl_perf.cpp
    rl/test_rng.cpp
    rl/test_trainer.cpp
)
target_link_libraries(test_rl PRIVATE hsac_catch_main hsac::rl Catch2::Catch2 Threads::Threads hsac_tests_warnings)
target_include_directories(test_rl PRIVATE ${PROJECT_SOURCE_DIR})
# the multi-threaded stress tests carry the tsan label (`ctest --preset tsan` runs only those)
catch_discover_tests(test_rl TEST_PREFIX "rl/" TEST_SPEC "~[threads]~[.]")
catch_discover_tests(test_rl TEST_PREFIX "rl/" TEST_SPEC "[threads]" PROPERTIES LABELS tsan)

# research/: the distribution-matching toy (issue 8), its own binary so the §8.5 fits run apart from test_rl
add_executable(test_research
    research/test_toy.cpp
)
target_link_libraries(test_research PRIVATE hsac_catch_main hsac::research Catch2::Catch2 hsac_tests_warnings)
target_include_directories(test_research PRIVATE ${PROJECT_SOURCE_DIR})
catch_discover_tests(test_research TEST_PREFIX "research/")

# well-formed but wrong checkpoints of registered envs' trainers (a seeded mutation loop; the long
# run is hidden: HSAC_FUZZ_CASES=100000 bin/test_checkpoint "[.fuzz]")
add_executable(test_checkpoint
    rl/test_checkpoint_fuzz.cpp
)
target_link_libraries(test_checkpoint PRIVATE hsac_catch_main hsac::rl hsac::envs Catch2::Catch2 Threads::Threads hsac_tests_warnings)
target_include_directories(test_checkpoint PRIVATE ${PROJECT_SOURCE_DIR})
catch_discover_tests(test_checkpoint TEST_PREFIX "rl/" PROPERTIES TIMEOUT 300)

add_executable(test_envs
    envs/test_batch.cpp
    envs/test_registry.cpp
    envs/test_goal.cpp
    envs/test_pendulum.cpp
    envs/test_platform.cpp
    envs/test_rng.cpp
    envs/test_reference_fuzz.cpp
    envs/test_lunar.cpp
    envs/test_walker.cpp
    envs/test_hfo.cpp
    envs/test_drive.cpp
)
target_link_libraries(test_envs PRIVATE hsac_catch_main hsac::envs Catch2::Catch2 hsac_tests_warnings)
target_include_directories(test_envs PRIVATE ${PROJECT_SOURCE_DIR})
# the reference trajectories travel with the repository (a copy of ../shared/reference/*.csv)
target_compile_definitions(test_envs PRIVATE HSAC_REFERENCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/reference")
# the Box2D ports' distribution checks over hundreds of episodes (tag [dist]) are end-to-end weight:
# dev preset only, like the training scripts
catch_discover_tests(test_envs TEST_PREFIX "envs/" TEST_SPEC "~[dist]")
catch_discover_tests(test_envs TEST_PREFIX "envs/" TEST_SPEC "[dist]" PROPERTIES LABELS e2e)
add_test(NAME envs/no_fused_multiply_add COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/envs/no_fused.sh $<TARGET_FILE:hsac_envs>)

# run/: the run library on its own (files, CSV, checkpoints, metrics.csv, the lock, sweep plan and
# statistics), without apps/ or any env
add_executable(test_run
    run/test_files.cpp
    run/test_csv.cpp
    run/test_checkpoint.cpp
    run/test_metrics.cpp
    run/test_dir_lock.cpp
    run/test_sweep_plan.cpp
    run/test_sweep_stats.cpp
)
target_link_libraries(test_run PRIVATE hsac_catch_main hsac::run Catch2::Catch2 hsac_tests_warnings)
target_include_directories(test_run PRIVATE ${PROJECT_SOURCE_DIR})
catch_discover_tests(test_run TEST_PREFIX "run/")

add_executable(test_apps
    apps/test_run_wiring.cpp
    apps/test_config.cpp
    apps/test_config_fuzz.cpp
    apps/test_svg.cpp
    apps/test_plot.cpp
    apps/test_plot_trace.cpp
    apps/test_plot_compare.cpp
)
target_link_libraries(test_apps PRIVATE hsac_catch_main hsac_app Catch2::Catch2 hsac_tests_warnings)
target_include_directories(test_apps PRIVATE ${PROJECT_SOURCE_DIR})
catch_discover_tests(test_apps TEST_PREFIX "apps/")
# the same bit-for-bit replays through the command line, and its refusal of a truncated file (exit 2)
set(HSAC_REF ${CMAKE_CURRENT_SOURCE_DIR}/data/reference)
foreach(env platform goal)
    add_test(NAME envs/hsac_replay_${env}
             COMMAND hsac replay --env ${env} --traj ${HSAC_REF}/${env}_traj.csv
                     --episodes ${HSAC_REF}/${env}_episodes.csv --source both --json)  # exit 0 iff all match
endforeach()
add_test(NAME envs/hsac_replay_rejects_truncated_file
         COMMAND hsac replay --env platform --traj ${CMAKE_CURRENT_SOURCE_DIR}/data/bad/platform_traj_truncated.csv
                 --episodes ${HSAC_REF}/platform_episodes.csv)
# the message names the file and line (exit 2; PASS_REGULAR_EXPRESSION checks the text, not the code)
set_tests_properties(envs/hsac_replay_rejects_truncated_file PROPERTIES
                     PASS_REGULAR_EXPRESSION "platform_traj_truncated.csv:[0-9]+: .*truncated")

# the hsac command end to end: refused input (exit 2, nothing written), and a SIGKILLed run that
# resumes to the same result as an uninterrupted one
add_test(NAME apps/cli_errors COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/cli_errors.sh $<TARGET_FILE:hsac>)
add_test(NAME apps/kill_resume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/kill_resume.sh $<TARGET_FILE:hsac>)
set_tests_properties(apps/kill_resume PROPERTIES TIMEOUT 600 LABELS e2e)
# run directories that cannot lose work or lie (issue 13): config.json reproduces its run, --resume
# records a changed budget, --stop-at and killed default runs resume, no stale temporaries, budget
# warnings, plain progress lines on a pipe
add_test(NAME apps/run_dirs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/run_dirs.sh $<TARGET_FILE:hsac>)
set_tests_properties(apps/run_dirs PROPERTIES TIMEOUT 600 LABELS e2e)
# hsac sweep end to end: a tiny three-seed sweep, a rerun that trains nothing, a lost summary that
# retrains one seed, a partial seed that resumes, a failing seed, and refused input (exit 2)
add_test(NAME apps/registry_env COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/registry_env.sh $<TARGET_FILE:hsac>)
add_test(NAME apps/policy_export COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/policy_export.sh $<TARGET_FILE:hsac>)
set_tests_properties(apps/registry_env apps/policy_export PROPERTIES LABELS e2e)
# a finished run's held-out suite (drive's test paths) in summary.json, as hsac eval --paths gives it,
# and in the sweep's table
add_test(NAME apps/drive_suite COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/drive_suite.sh $<TARGET_FILE:hsac>)
set_tests_properties(apps/drive_suite PROPERTIES LABELS e2e)
# model selection on validation paths (select_paths): select.csv, selected.bin, the summary's suite
# of the selected policy, resume to the same files, a replaced policy file refused
add_test(NAME apps/drive_select COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/drive_select.sh $<TARGET_FILE:hsac>)
set_tests_properties(apps/drive_select PROPERTIES LABELS e2e)
# 20 SIGKILLs at random moments, resumed each time: the run directory equals an uninterrupted run's.
# A process timing test: too slow under the sanitizers (the asan preset skips the nosan label)
add_test(NAME apps/kill_anywhere COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/kill_anywhere.sh $<TARGET_FILE:hsac> 20 1)
set_tests_properties(apps/kill_anywhere PROPERTIES LABELS "nosan;e2e")
add_test(NAME apps/sweep COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/sweep.sh $<TARGET_FILE:hsac>)
set_tests_properties(apps/sweep PROPERTIES TIMEOUT 600 LABELS e2e)
# hsac sweep under mpirun (issue 20): the single-process numbers, a lost rank and a killed training
# finished elsewhere, refusals on every rank. Built with MPI only (HSAC_MPI)
if(HSAC_MPI)
    add_test(NAME dist/sweep_mpi COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dist/sweep_mpi.sh $<TARGET_FILE:hsac>)
    set_tests_properties(dist/sweep_mpi PROPERTIES TIMEOUT 600 LABELS "nosan;e2e")
    # hsac train --distributed: 1 learner + 2 actors learn Platform, bit-identical reruns, a killed
    # actor survived, refusals
    add_test(NAME dist/train_mpi COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dist/train_mpi.sh $<TARGET_FILE:hsac>)
    set_tests_properties(dist/train_mpi PROPERTIES TIMEOUT 900 LABELS "nosan;e2e")
endif()

# capi/: the C API from C++ (policy files from nn/, compared with nn::policy_act); the two-thread case
# carries the tsan label
add_executable(test_capi
    capi/test_capi.cpp
)
target_link_libraries(test_capi PRIVATE hsac_catch_main hsac::policy hsac::env hsac::nn Catch2::Catch2 Threads::Threads
                      hsac_tests_warnings)
target_include_directories(test_capi PRIVATE ${PROJECT_SOURCE_DIR})
catch_discover_tests(test_capi TEST_PREFIX "capi/" TEST_SPEC "~[threads]")
catch_discover_tests(test_capi TEST_PREFIX "capi/" TEST_SPEC "[threads]" PROPERTIES LABELS tsan)
# the C API from C99 (act_dump), the ONNX export against it, and the installed package consumed by
# examples/ (not under the sanitizers: a plain C program cannot load sanitized libraries first)
enable_language(C)
add_executable(capi_act_dump capi/act_dump.c)
set_target_properties(capi_act_dump PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(capi_act_dump PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(capi_act_dump PRIVATE hsac::policy)
add_executable(capi_make_policy capi/make_policy.cpp)
target_link_libraries(capi_make_policy PRIVATE hsac::nn hsac_tests_warnings)
target_include_directories(capi_make_policy PRIVATE ${PROJECT_SOURCE_DIR})
add_test(NAME capi/onnx_export COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/capi/onnx_export.sh $<TARGET_FILE:hsac>
                                       $<TARGET_FILE:capi_act_dump> $<TARGET_FILE:capi_make_policy>)
add_test(NAME capi/install_consume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/capi/install_consume.sh ${CMAKE_BINARY_DIR}
                                           ${PROJECT_SOURCE_DIR})
# (the C API's memory safety is test_capi's fuzz case, which does run under ASan; these two train
# Platform twice, minutes in the asan preset's Debug build)
set_tests_properties(capi/install_consume capi/onnx_export PROPERTIES LABELS "nosan;e2e" TIMEOUT 300)

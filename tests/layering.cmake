cmake_minimum_required(VERSION 3.24)
# Fails when a file includes a project header from a layer it may not use (STYLE.md B.2).
# Run: cmake -DROOT=<repo> -P tests/layering.cmake
set(allowed_kernels "kernels")
set(allowed_nn "kernels;nn")
set(allowed_rl "kernels;nn;rl")
# research/: the paper's experiments beside training (the distribution-matching toy); only apps and
# perf may use it, so nothing in the core layers depends on an experiment
set(allowed_research "kernels;nn;rl;research")
# run/: the run library (run directories, checkpoints, metrics, sweeps); below apps, above rl
set(allowed_run "kernels;nn;rl;run")
# dist/: MPI sweeps and actors, above the run library
set(allowed_dist "kernels;nn;rl;run;dist")
set(allowed_envs "envs")
# capi/: the C API's libraries over include/hsac/ ("hsac/..."); policy.cpp may use only nn and
# kernels (checked below), env.cpp the env registry
set(allowed_capi "kernels;nn;envs;hsac;capi")
# export/: other formats of a policy file (ONNX)
set(allowed_export "kernels;nn;export")
set(allowed_apps "kernels;nn;rl;run;dist;research;envs;apps;perf;hsac;export")
set(allowed_perf "kernels;nn;rl;run;research;envs;perf")
set(bad "")
foreach(layer kernels nn rl run dist research envs capi export apps perf)
    file(GLOB_RECURSE files "${ROOT}/${layer}/*.h" "${ROOT}/${layer}/*.cpp")
    foreach(f ${files})
        file(STRINGS "${f}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*\"[a-z_]+/")
        foreach(line ${lines})
            string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*\"([a-z_]+)/.*" "\\1" dep "${line}")
            if(NOT dep IN_LIST allowed_${layer})
                file(RELATIVE_PATH rel "${ROOT}" "${f}")
                list(APPEND bad "${rel}: ${layer} may not include ${dep}/ (${line})")
            endif()
        endforeach()
    endforeach()
endforeach()
# libhsac_policy links nn and kernels only: its source may not reach the envs
file(GLOB capi_policy "${ROOT}/capi/policy*.cpp" "${ROOT}/capi/policy*.h")
foreach(f ${capi_policy})
    file(STRINGS "${f}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*\"envs/")
    if(lines)
        file(RELATIVE_PATH rel "${ROOT}" "${f}")
        list(APPEND bad "${rel}: the policy C API may not include envs/")
    endif()
endforeach()
if(bad)
    list(JOIN bad "\n" msg)
    message(FATAL_ERROR "layering violations:\n${msg}")
endif()
message(STATUS "layering ok")

#!/usr/bin/env bash
# Peer baseline RLtools (https://github.com/rl-tools/rl-tools, header-only C++): builds and runs
#   update:   perf/baselines/rltools/sac_update.cpp, RLtools' own continuous SAC update (both critics
#             with their targets, the actor, the Polyak step) at compile-time sizes, in updates/s;
#   pendulum: RLtools' own Pendulum-v1 SAC example (src/rl/environments/pendulum/sac/cpu/training.cpp,
#             10000 steps), its wall time per run.
#
#   perf/baselines/rltools/build_and_run.sh RLTOOLS_DIR BUILD_DIR update OBS ACT HIDDEN LAYERS BATCH
#       [--reps R] [--updates N] [--backend openblas|generic] [--fast-math]
#   perf/baselines/rltools/build_and_run.sh RLTOOLS_DIR BUILD_DIR pendulum [--seeds A-B | --runs N] [--benchmark]
#
# RLTOOLS_DIR is an RLtools source tree (no submodules or downloads are needed: only its include/ and
# the example's source), BUILD_DIR takes the binaries (one per size and backend; a binary is rebuilt
# only when it is missing or older than its source). Nothing is ever downloaded.
#
# update: g++-12 -std=c++20 -O3 -march=native, LAYERS hidden layers of width HIDDEN (ReLU) in the actor
#   and both critics, BATCH rows for actor and critic. --backend openblas (default, the fastest here:
#   RLtools' CPU_OPENBLAS device, -lopenblas) or generic (its plain CPU device). --fast-math adds
#   -ffast-math, which RLtools' own CMake adds to every target (a separate binary). The last stdout
#   line is sac_update's JSON object.
# pendulum: built as RLtools' CMake builds the target rl_environments_pendulum_sac_blas (its flags,
#   read off a configured RLtools build: -O3 -DNDEBUG -O3 -ffast-math -march=native, OpenBLAS, JSON on,
#   HDF5 and TensorBoard off; -std=gnu++17, g++-12); --benchmark builds rl_environments_pendulum_sac_benchmark
#   instead (-DBENCHMARK -Ofast: no evaluation episodes). The example takes no seed (its main() runs
#   run(0) and run() seeds with 0), so --seeds A-B only sets the number of runs, B-A+1 (default 10),
#   and every run trains the same seed. Each run's wall time is taken with date +%s.%N around it; the
#   last line is a JSON object with the median and range and, without --benchmark, the mean return
#   of the example's final evaluation of each run (the example sets EVALUATION_EPISODES = 100, but
#   RLtools' evaluation step reads NUM_EVALUATION_EPISODES, default 10: it evaluates 10 episodes every
#   1000 steps, inside the timed wall).
#
# Every run is made with the machine's OpenBLAS overrides removed and one BLAS thread:
#   env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
set -euo pipefail

script_dir=$(cd "$(dirname "$0")" && pwd)
cxx=${CXX_RLTOOLS:-g++-12}
run_env=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1)

die() {
    echo "build_and_run.sh: $*" >&2
    exit 1
}
usage() {
    sed -n '8,10p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

[ $# -ge 3 ] || usage
rltools=$1 build=$2 mode=$3
shift 3

# --- the RLtools tree --------------------------------------------------------------------------
[ -d "$rltools" ] || die "RLTOOLS_DIR '$rltools' is not a directory"
rltools=$(cd "$rltools" && pwd)
for f in include/rl_tools/rl_tools.h include/rl_tools/version.h \
         include/rl_tools/rl/algorithms/sac/loop/core/operations_generic.h \
         include/rl_tools/devices/cpu_openblas.h; do
    [ -f "$rltools/$f" ] || die "'$rltools' does not look like an RLtools tree: $f is missing
    (extract one with: git -C <mirror> archive HEAD | tar -x -C <dir>)"
done
command -v "$cxx" >/dev/null || die "$cxx is missing (apt-get install g++-12), or set CXX_RLTOOLS"
mkdir -p "$build"
build=$(cd "$build" && pwd)
case "$build/" in "$script_dir"/*) die "BUILD_DIR must not be inside the source tree ($build)" ;; esac
# the commit: RLTOOLS_COMMIT if set, else the tree's own git HEAD when RLTOOLS_DIR is a checkout's top
commit=""
if [ "$(git -C "$rltools" rev-parse --show-toplevel 2>/dev/null || true)" = "$rltools" ]; then
    commit=$(git -C "$rltools" rev-parse HEAD 2>/dev/null || true)
fi
commit=${RLTOOLS_COMMIT:-$commit}

openblas_check() {
    echo 'int main(){}' | "$cxx" -x c++ - -o /dev/null -lopenblas 2>/dev/null \
        || die "libopenblas is not linkable: apt-get install -y libopenblas-dev (or use --backend generic)"
}

# median_range FILE: "median min max" of the numbers in FILE, one a line
median_range() {
    sort -g "$1" | awk '{v[NR]=$1} END {m = NR % 2 ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2; printf "%.4f %.4f %.4f\n", m, v[1], v[NR]}'
}

positive() {
    [[ "$2" =~ ^[1-9][0-9]*$ ]] || die "$1 must be a positive integer, got '$2'"
}

case "$mode" in
update)
    [ $# -ge 5 ] || usage
    obs=$1 act=$2 hidden=$3 layers=$4 batch=$5
    shift 5
    for v in "obs:$obs" "act:$act" "hidden:$hidden" "layers:$layers" "batch:$batch"; do positive "${v%%:*}" "${v#*:}"; done
    reps=5 updates="" backend=openblas fast=0
    while [ $# -gt 0 ]; do
        case "$1" in
            --reps) reps=${2:?--reps needs a value}; positive --reps "$reps"; shift 2 ;;
            --updates) updates=${2:?--updates needs a value}; positive --updates "$updates"; shift 2 ;;
            --backend) backend=${2:?--backend needs a value}; shift 2 ;;
            --fast-math) fast=1; shift ;;
            *) usage ;;
        esac
    done
    src=$script_dir/sac_update.cpp
    [ -f "$src" ] || die "$src is missing"
    flags=(-std=c++20 -O3 -march=native)
    suffix=""
    if [ "$fast" = 1 ]; then
        flags+=(-ffast-math)
        suffix=_fastmath
    fi
    libs=()
    case "$backend" in
        openblas) openblas_check; flags+=(-DRL_TOOLS_BACKEND_ENABLE_OPENBLAS); libs=(-lopenblas) ;;
        generic) ;;
        *) die "--backend is openblas or generic, got '$backend'" ;;
    esac
    bin=$build/sac_update_o${obs}_a${act}_h${hidden}_l${layers}_b${batch}_${backend}${suffix}
    if [ ! -x "$bin" ] || [ ! "$bin" -nt "$src" ]; then
        echo "compiling $bin: $cxx ${flags[*]} -DOBS=$obs -DACT=$act -DHIDDEN=$hidden -DLAYERS=$layers -DBATCH=$batch ${libs[*]}" >&2
        "$cxx" "${flags[@]}" -DOBS="$obs" -DACT="$act" -DHIDDEN="$hidden" -DLAYERS="$layers" -DBATCH="$batch" \
            -I"$rltools/include" "$src" -o "$bin.tmp" "${libs[@]}" || die "compiling sac_update.cpp failed"
        mv "$bin.tmp" "$bin"
    fi
    echo "RLtools ${commit:-(commit unknown)} at $rltools; $cxx ${flags[*]}; load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
    "${run_env[@]}" "$bin" --reps "$reps" ${updates:+--updates "$updates"}
    ;;
pendulum)
    runs=10 bench=0
    while [ $# -gt 0 ]; do
        case "$1" in
            --seeds)
                s=${2:?--seeds needs A-B}
                if [[ "$s" =~ ^([0-9]+)-([0-9]+)$ ]] && [ "${BASH_REMATCH[2]}" -ge "${BASH_REMATCH[1]}" ]; then
                    runs=$((BASH_REMATCH[2] - BASH_REMATCH[1] + 1))
                elif [[ "$s" =~ ^[0-9]+$ ]]; then
                    runs=1
                else
                    die "--seeds wants A-B (e.g. 0-9), got '$s'"
                fi
                shift 2 ;;
            --runs) runs=${2:?--runs needs a value}; positive --runs "$runs"; shift 2 ;;
            --benchmark) bench=1; shift ;;
            *) usage ;;
        esac
    done
    rel=src/rl/environments/pendulum/sac/cpu/training.cpp
    src=$rltools/$rel
    [ -f "$src" ] && [ -f "${src%.cpp}.h" ] || die "'$rltools' has no $rel (and training.h): not the RLtools layout this script knows"
    openblas_check
    # the flags of RLtools' CMake targets (CMakeLists.txt: rl_tools_full's -O3 -ffast-math -march=native
    # and warnings; cmake/autodetect: OpenBLAS and system nlohmann_json found; the targets' own defines)
    common=(-DRL_TOOLS_BACKEND_ENABLE_BLAS -DRL_TOOLS_BACKEND_ENABLE_OPENBLAS -DRL_TOOLS_DISABLE_HDF5
            -DRL_TOOLS_DISABLE_TENSORBOARD -DRL_TOOLS_ENABLE_JSON -I"$rltools/include")
    warn=(-Werror -Wall -Wextra -Wno-unused-parameter -Wno-unused-local-typedefs -Wno-unused-variable -Wno-unused-but-set-variable)
    if [ "$bench" = 1 ]; then
        target=rl_environments_pendulum_sac_benchmark
        flags=(-DBENCHMARK "${common[@]}" -O3 -DNDEBUG -Ofast -march=native -O3 -ffast-math "${warn[@]}" -std=gnu++17)
    else
        target=rl_environments_pendulum_sac_blas
        flags=("${common[@]}" -O3 -DNDEBUG -O3 -ffast-math -march=native "${warn[@]}" -std=gnu++17)
    fi
    bin=$build/$target
    if [ ! -x "$bin" ] || [ ! "$bin" -nt "$src" ] || [ ! "$bin" -nt "${src%.cpp}.h" ]; then
        echo "compiling $bin: $cxx ${flags[*]} $rel -lopenblas" >&2
        "$cxx" "${flags[@]}" "$src" -o "$bin.tmp" -lopenblas || die "compiling the Pendulum example failed"
        mv "$bin.tmp" "$bin"
    fi
    echo "RLtools ${commit:-(commit unknown)} at $rltools; $target; $runs runs (the example takes no seed: every run uses seed 0); load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
    rundir=$build/pendulum-runs
    mkdir -p "$rundir"
    tmp=$(mktemp -d)
    trap 'rm -rf "$tmp"' EXIT
    : >"$tmp/walls"
    : >"$tmp/returns"
    for i in $(seq 1 "$runs"); do
        t0=$(date +%s.%N)
        (cd "$rundir" && "${run_env[@]}" "$bin") >"$tmp/out" 2>"$tmp/err" || { cat "$tmp/out" "$tmp/err" >&2; die "run $i failed"; }
        t1=$(date +%s.%N)
        wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.4f", b - a}')
        echo "$wall" >>"$tmp/walls"
        inner=$(sed -n 's/^Time: \([0-9.]*\)s$/\1/p' "$tmp/out" | tail -1)
        ret=$(sed -n 's/^Step: [0-9]*\/[0-9]* Mean return: \([-0-9.e+]*\) .*/\1/p' "$tmp/out" | tail -1)
        if [ -n "$ret" ]; then echo "$ret" >>"$tmp/returns"; fi
        echo "run $i: wall ${wall} s (the example's own timer: ${inner:-?} s)${ret:+, final evaluation mean return $ret}"
    done
    read -r med lo hi < <(median_range "$tmp/walls")
    returns=""
    [ ! -s "$tmp/returns" ] || returns=",\"returns\":[$(paste -sd, "$tmp/returns")]"
    echo "{\"impl\":\"rltools_pendulum_example\",\"wall_s_median\":$med,\"wall_s_range\":[$lo,$hi],\"runs\":$runs,\"source\":\"$rel\",\"target\":\"$target\",\"seeded\":false,\"rltools_commit\":\"${commit:-unknown}\"$returns}"
    ;;
*)
    usage
    ;;
esac

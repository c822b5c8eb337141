#!/usr/bin/env bash
# Env steps/s collected by `hsac train --distributed` with R = 2, 3, 4 ranks (1 learner, R - 1
# actors; oversubscribed beyond the cores) against the single-process trainer, in one invocation:
# Platform's default preset, TOTAL env steps (default 40000), evaluation only at the end (10
# episodes), REPS runs of each (default 5). The rate is env_steps / train_loop_s of summary.json
# (the training loop: evaluation and checkpoint time excluded). Prints one table row per setting:
# median [min, max]. Not part of CI. Usage: perf/dist_throughput.sh path/to/hsac [REPS] [TOTAL]
set -euo pipefail
hsac=$1
reps=${2:-5}
total=${3:-40000}
dir=$(mktemp -d /tmp/hsac_dist_tp_XXXXXX)
trap 'rm -rf "$dir"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
common=(--env platform --seed 1 --quiet --json --set total_env_steps="$total" --set eval_every=0
    --set final_eval_episodes=10)
rate() { tail -1 "$1" | /usr/bin/python3 -c 'import json,sys; s=json.load(sys.stdin); print(s["env_steps"]/s["train_loop_s"])'; }
row() {
    local name=$1
    shift
    local rates=()
    for k in $(seq "$reps"); do
        "$@" "${common[@]}" --out "$dir/$name-$k" > "$dir/$name-$k.out" 2> "$dir/$name-$k.err" ||
            { echo "$name run $k failed: $(grep -v PMIX "$dir/$name-$k.err" | tail -3)"; exit 1; }
        rates+=("$(rate "$dir/$name-$k.out")")
    done
    printf '%s\n' "${rates[@]}" | /usr/bin/python3 -c '
import sys, statistics
v = sorted(float(x) for x in sys.stdin)
print(f"| {sys.argv[1]} | {statistics.median(v):.0f} | [{v[0]:.0f}, {v[-1]:.0f}] |")' "$name"
}
echo "| setting (Platform default, $total env steps, $reps runs) | env steps/s, median | range |"
echo "|---|---|---|"
row "single process" "$hsac" train
for R in 2 3 4; do
    row "R=$R deterministic lock-step" timeout 600 mpirun --oversubscribe -n "$R" "$hsac" train --distributed --deterministic
    row "R=$R arrival order, K=2, M=4" timeout 600 mpirun --oversubscribe -n "$R" "$hsac" train --distributed --max-lag 2 --snapshot-every 4
done

#!/usr/bin/env bash
# hsac sweep under mpirun (dist/sweep_mpi.h), loopback only: the numbers of `mpirun -n 2` are a
# single-process sweep's; a rerun trains nothing; a worker rank killed mid-sweep (mpirun
# --enable-recovery) has its seed finished elsewhere, as has a training killed on a worker; a
# refused sweep directory and a bad flag end every rank with exit 2 instead of hanging.
# Usage: sweep_mpi.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_sweep_mpi_XXXXXX)
trap 'pkill -9 -f "$dir" 2>/dev/null; rm -rf "$dir"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
mpi=(timeout 300 mpirun --oversubscribe -n)
sets=(--env platform --protocol preset --set warmup_steps=200 --set learning_starts=200 --set final_eval_episodes=20
      --set eval_every=0 --jobs 1 --quiet --json)
fail() {
    echo "FAIL: $*"
    exit 1
}
# sweep.json's seeds, metrics and statistics must be identical
same_numbers() {
    python3 - "$1" "$2" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
pick = lambda j: ([(r["seed"], r["metric"], r["env_steps"], r["updates"]) for r in j["seeds"]], j["stats"][j["metric"]], j["failed"])
assert pick(a) == pick(b), (pick(a), pick(b))
PY
}
# the pid of the sweep process of MPI rank $1 whose command line names $2
rank_pid() {
    for p in $(pgrep -f "hsac sweep .*$2"); do
        tr '\0' '\n' < /proc/"$p"/environ 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=$1" && echo "$p" && return
    done
}
# waits until rank $1 of the sweep into $2 runs a training; prints that training's pid
rank_child() {
    for _ in $(seq 600); do
        p=$(rank_pid "$1" "$2")
        c=${p:+$(pgrep -P "$p" | head -1)}
        [ -n "$c" ] && echo "$p $c" && return
        sleep 0.05
    done
}

# 1. the same numbers as a single-process sweep, and a rerun that trains nothing
"$hsac" sweep "${sets[@]}" --set total_env_steps=600 --seeds 0-3 --out "$dir/one" > "$dir/one.out" 2>&1 ||
    fail "single-process sweep: $(tail -3 "$dir/one.out")"
"${mpi[@]}" 2 "$hsac" sweep "${sets[@]}" --set total_env_steps=600 --seeds 0-3 --out "$dir/two" > "$dir/two.out" 2>&1 ||
    fail "mpirun -n 2 sweep exited $?: $(tail -5 "$dir/two.out")"
same_numbers "$dir/one/sweep.json" "$dir/two/sweep.json" || fail "mpirun -n 2 gave other numbers"
for f in table.md curve.svg sweep_config.json seed-3/summary.json; do [ -s "$dir/two/$f" ] || fail "no two/$f"; done
before=$(stat -c '%n %.9Y' "$dir"/two/seed-*/summary.json)
"${mpi[@]}" 2 "$hsac" sweep "${sets[@]}" --set total_env_steps=600 --seeds 0-3 --out "$dir/two" > "$dir/rerun.out" 2>&1 ||
    fail "rerun exited $?"
[ "$(stat -c '%n %.9Y' "$dir"/two/seed-*/summary.json)" = "$before" ] || fail "the rerun retrained a finished seed"
same_numbers "$dir/one/sweep.json" "$dir/two/sweep.json" || fail "the rerun changed the numbers"

# 2. a worker rank killed while it trains: its seed goes to another rank; same numbers
# trainings of a few seconds each, so a kill lands while one runs
long=(--set total_env_steps=20000 --seeds 0-3)
"$hsac" sweep "${sets[@]}" "${long[@]}" --out "$dir/ref" > "$dir/ref.out" 2>&1 || fail "reference sweep"
"${mpi[@]}" 3 --enable-recovery "$hsac" sweep "${sets[@]}" "${long[@]}" --rank-timeout 3 --out "$dir/lost" \
    > "$dir/lost.out" 2> "$dir/lost.err" &
job=$!
read -r victim child <<<"$(rank_child 2 "$dir/lost")"
[ -n "$victim" ] || fail "rank 2 never started a training"
kill -9 "$victim"
wait "$job" || fail "the sweep that lost rank 2 exited $?: $(grep -v PMIX "$dir/lost.err" | tail -5)"
grep -q "rank 2 (.*) lost" "$dir/lost.err" || fail "no message about the lost rank: $(cat "$dir/lost.err")"
same_numbers "$dir/ref/sweep.json" "$dir/lost/sweep.json" || fail "the sweep that lost a rank gave other numbers"

# 3. a training killed on a worker is retried on another rank
"${mpi[@]}" 2 "$hsac" sweep "${sets[@]}" "${long[@]}" --out "$dir/killed" > "$dir/killed.out" 2> "$dir/killed.err" &
job=$!
read -r worker child <<<"$(rank_child 1 "$dir/killed")"
[ -n "$child" ] || fail "rank 1 never started a training"
kill -9 "$child"
wait "$job" || fail "the sweep with a killed training exited $?: $(tail -5 "$dir/killed.err")"
grep -q "retrying it on another rank" "$dir/killed.err" || fail "the killed training was not retried"
same_numbers "$dir/ref/sweep.json" "$dir/killed/sweep.json" || fail "the retried sweep gave other numbers"

# 4. refusals end every rank with exit 2: a directory of another configuration, a bad flag
"${mpi[@]}" 2 "$hsac" sweep "${sets[@]}" --set total_env_steps=700 --seeds 0-3 --out "$dir/two" > "$dir/cfg.out" 2>&1
rc=$?
[ $rc -ne 0 ] && [ $rc -ne 124 ] || fail "another configuration for the same DIR: exit $rc"
grep -q "another configuration" "$dir/cfg.out" || fail "no message naming the configuration: $(cat "$dir/cfg.out")"
"${mpi[@]}" 2 "$hsac" sweep "${sets[@]}" --set no_such_key=1 --out "$dir/bad" > "$dir/bad.out" 2>&1
rc=$?
[ $rc -ne 0 ] && [ $rc -ne 124 ] || fail "a bad --set under mpirun: exit $rc"
grep -q "no_such_key" "$dir/bad.out" || fail "no message naming the bad key"
[ ! -e "$dir/bad" ] || fail "a refused sweep wrote $dir/bad"
echo "ok"

#!/usr/bin/env bash
# hsac train --distributed (dist/actors.h), loopback only: 1 learner + 2 actor ranks train Platform's
# default preset to >= 0.95 in deterministic mode, bit-identically on rerun, with the actor columns
# in metrics.csv; hsac eval of the run's checkpoint reproduces its number; a deterministic run
# stopped and resumed (--max-lag 2, so rows in flight travel in the checkpoint) ends with the
# uninterrupted run's bits and metrics; the arrival-order mode finishes, and resumes; a killed
# actor rank is dropped and the run finishes on the other (both modes), and that run resumes with
# the lost rank idle; hsac bench mpi reports sane numbers; wrong launches and wrong resumes are
# refused (exit 2).
# Usage: train_mpi.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_train_mpi_XXXXXX)
trap 'pkill -9 -f "$dir" 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$dir"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpi=(timeout 300 mpirun --oversubscribe -n 3)
train=("$hsac" train --distributed --deterministic --env platform --seed 1 --quiet --json)
fail() {
    echo "FAIL: $*"
    exit 1
}
last_json() { tail -1 "$1" | grep -o "\"$2\":[^,}]*" | cut -d: -f2-; }

# 1. deterministic: >= 0.95, the same bits twice, and hsac eval of its checkpoint gives its number
"${mpi[@]}" "${train[@]}" --out "$dir/a" > "$dir/a.out" 2> "$dir/a.err" || fail "first run exited $?: $(grep -v PMIX "$dir/a.err" | tail -5)"
"${mpi[@]}" "${train[@]}" --out "$dir/b" > "$dir/b.out" 2> "$dir/b.err" || fail "second run exited $?"
ret=$(last_json "$dir/a.out" eval_return_mean)
awk -v r="$ret" 'BEGIN { exit !(r >= 0.95) }' || fail "Platform with 2 actors returned $ret"
[ "$(last_json "$dir/a.out" state_hash)" = "$(last_json "$dir/b.out" state_hash)" ] ||
    fail "deterministic reruns differ: $(last_json "$dir/a.out" state_hash) vs $(last_json "$dir/b.out" state_hash)"
[ "$(last_json "$dir/a.out" env_steps)" = 20000 ] || fail "the run took $(last_json "$dir/a.out" env_steps) env steps"
"$hsac" eval --checkpoint "$dir/a/checkpoints/latest.bin" --json > "$dir/eval.out" 2>&1 || fail "hsac eval of the run"
[ "$(last_json "$dir/eval.out" eval_return_mean)" = "$ret" ] ||
    fail "hsac eval gave $(last_json "$dir/eval.out" eval_return_mean), the run $ret"

head -1 "$dir/a/metrics.csv" | grep -q ",actors_live,actor_lag_mean,actor_lag_max$" || fail "no actor columns in metrics.csv"
[ "$(tail -1 "$dir/a/metrics.csv" | cut -d, -f28-)" = "2,0,0" ] ||
    fail "lock-step actors: $(tail -1 "$dir/a/metrics.csv" | cut -d, -f28-) (live, mean and max lag), not 2,0,0"

# 2. resume: deterministic, 2 ticks of lag, stopped at 7000 steps and resumed = uninterrupted
lagged=("$hsac" train --distributed --deterministic --max-lag 2 --snapshot-every 4 --quiet --json)
"${mpi[@]}" "${lagged[@]}" --env platform --seed 1 --out "$dir/d" > "$dir/d.out" 2> "$dir/d.err" || fail "lagged run exited $?"
"${mpi[@]}" "${lagged[@]}" --env platform --seed 1 --out "$dir/e" --stop-at 7000 > /dev/null 2> "$dir/e.err" ||
    fail "stopped run exited $?"
"${mpi[@]}" "${lagged[@]}" --resume "$dir/e" > "$dir/e.out" 2> "$dir/e.err" ||
    fail "resumed run exited $?: $(grep -v PMIX "$dir/e.err" | tail -5)"
[ "$(last_json "$dir/d.out" state_hash)" = "$(last_json "$dir/e.out" state_hash)" ] ||
    fail "resumed run's state $(last_json "$dir/e.out" state_hash) is not the uninterrupted $(last_json "$dir/d.out" state_hash)"
# every column but the wall and the two rates
cols() { cut -d, -f1,2,4-17,20- "$1"; }
[ "$(cols "$dir/d/metrics.csv")" = "$(cols "$dir/e/metrics.csv")" ] || fail "resumed metrics.csv differs"
lag=$(tail -1 "$dir/d/metrics.csv" | cut -d, -f30)
[ "$lag" -gt 0 ] && [ "$lag" -le 24 ] || fail "lagged actors' max lag is $lag updates, not in (0, 24]"

# 3. arrival order (no --deterministic): finishes, and a stopped run resumes to its budget
fast=("$hsac" train --distributed --max-lag 2 --quiet --json --env platform --seed 1)
"${mpi[@]}" "${fast[@]}" --out "$dir/f" --stop-at 7000 > /dev/null 2> "$dir/f.err" || fail "arrival-order run exited $?"
"${mpi[@]}" "$hsac" train --distributed --max-lag 2 --quiet --json --resume "$dir/f" > "$dir/f.out" 2> "$dir/f.err" ||
    fail "arrival-order resume exited $?: $(grep -v PMIX "$dir/f.err" | tail -5)"
[ "$(last_json "$dir/f.out" env_steps)" -ge 20000 ] || fail "arrival-order run took $(last_json "$dir/f.out" env_steps) steps"

# 4. an actor rank killed mid-run: dropped with a message, the run finishes on the other
kill_actor() {
    local run=$1
    shift
    "${mpi[@]}" --enable-recovery "$@" --actor-timeout 2 --out "$dir/$run" > "$dir/$run.out" 2> "$dir/$run.err" &
    local job=$! victim=""
    for _ in $(seq 400); do
        for p in $(pgrep -f "hsac train --distributed.*$dir/$run"); do
            tr '\0' '\n' < /proc/"$p"/environ 2>/dev/null | grep -qx OMPI_COMM_WORLD_RANK=2 && victim=$p
        done
        # once it has acted for a while
        [ -n "$victim" ] && [ -s "$dir/$run/metrics.csv" ] && break
        sleep 0.05
    done
    [ -n "$victim" ] || fail "$run: no actor rank 2 to kill"
    kill -9 "$victim"
    wait "$job" || fail "$run: the run that lost an actor exited $?: $(grep -v PMIX "$dir/$run.err" | tail -5)"
    grep -q "actor rank 2 sent nothing for 2 s" "$dir/$run.err" || fail "$run: no message about the lost actor"
    [ "$(last_json "$dir/$run.out" env_steps)" -ge 20000 ] || fail "$run: the run that lost an actor stopped early"
}
kill_actor k "${train[@]}"
kill_actor k2 "${fast[@]}"
# the run that lost rank 2, resumed with a larger budget: rank 2 idles (parked), rank 1 steps on
"${mpi[@]}" "$hsac" train --distributed --deterministic --resume "$dir/k" --set total_env_steps=24000 --quiet --json \
    > "$dir/kr.out" 2> "$dir/kr.err" || fail "resume of the run that lost an actor exited $?: $(grep -v PMIX "$dir/kr.err" | tail -3)"
[ "$(last_json "$dir/kr.out" env_steps)" -ge 24000 ] || fail "the resumed run that lost an actor stopped early"
[ "$(tail -1 "$dir/k/metrics.csv" | cut -d, -f28)" = 1 ] || fail "the resumed run does not count one live actor"

# 5. refusals
expect() {
    local what=$1
    shift
    "$@" > "$dir/x.out" 2>&1
    local rc=$?
    [ $rc -eq 2 ] || fail "exit $rc, not 2: $*"
    grep -q -- "$what" "$dir/x.out" || fail "no '$what' from: $* ($(tail -2 "$dir/x.out"))"
}
expect "run it under mpirun" "$hsac" train --distributed --env platform --out "$dir/x"
expect "needs --distributed" "$hsac" train --deterministic --env platform --out "$dir/x"
[ ! -e "$dir/x" ] || fail "a refused run created its directory"
"${mpi[@]}" "$hsac" train --env platform --out "$dir/y" > "$dir/y.out" 2>&1
[ $? -ne 0 ] || fail "mpirun without --distributed was accepted"
grep -q "without --distributed" "$dir/y.out" || fail "no message for mpirun without --distributed"
expect "is a distributed run" "$hsac" train --resume "$dir/a"
expect "resume it with mpirun -n 3" timeout 300 mpirun --oversubscribe -n 2 "${lagged[@]}" --resume "$dir/e"
expect "a resume keeps them" "${mpi[@]}" "$hsac" train --distributed --deterministic --resume "$dir/e"
"$hsac" train --env platform --set total_env_steps=2000 --quiet --out "$dir/s" > /dev/null 2>&1 || fail "single-process run"
expect "single-process run's" "${mpi[@]}" "$hsac" train --distributed --resume "$dir/s"

# 6. hsac bench mpi: sizes from the preset, positive times; refused outside mpirun
timeout 120 mpirun --oversubscribe -n 2 "$hsac" bench mpi --env platform --reps 1 --count 10 --json > "$dir/bm.out" 2>&1 ||
    fail "bench mpi exited $?: $(tail -3 "$dir/bm.out")"
tail -1 "$dir/bm.out" | /usr/bin/python3 -c '
import json, sys
b = json.load(sys.stdin)
assert b["rows"]["bytes"] == 16 + 8 * b["rows_bytes_per_transition"], b["rows"]
assert b["credit"]["bytes"] == 24 and b["snapshot"]["bytes"] > 24, b
for m in ("credit", "rows", "snapshot"):
    for k in ("latency_us", "ingest_us", "post_us"):
        assert 0 < b[m][k]["lo"] <= b[m][k]["median"] <= b[m][k]["hi"], (m, k, b[m][k])
' || fail "bench mpi JSON: $(tail -1 "$dir/bm.out")"
expect "run it under mpirun" "$hsac" bench mpi --env platform
echo ok

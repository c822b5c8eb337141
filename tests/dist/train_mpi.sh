#!/usr/bin/env bash
# hsac train --distributed (dist/actors.h), loopback only: 1 learner + 2 actor ranks train Platform's
# default preset to >= 0.95 in deterministic mode, bit-identically on rerun; hsac eval of the run's
# checkpoint reproduces its number; a killed actor rank is dropped and the run finishes on the
# other; wrong launches and a resume of a distributed run are refused (exit 2).
# Usage: train_mpi.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_train_mpi_XXXXXX)
trap 'pkill -9 -f "$dir" 2>/dev/null; rm -rf "$dir"' EXIT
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

# 2. an actor rank killed mid-run: dropped with a message, the run finishes on the other
"${mpi[@]}" --enable-recovery "${train[@]}" --actor-timeout 2 --out "$dir/k" > "$dir/k.out" 2> "$dir/k.err" &
job=$!
victim=""
for _ in $(seq 400); do
    for p in $(pgrep -f "hsac train --distributed.*$dir/k"); do
        tr '\0' '\n' < /proc/"$p"/environ 2>/dev/null | grep -qx OMPI_COMM_WORLD_RANK=2 && victim=$p
    done
    # once it has acted for a while
    [ -n "$victim" ] && [ -s "$dir/k/metrics.csv" ] && break
    sleep 0.05
done
[ -n "$victim" ] || fail "no actor rank 2 to kill"
kill -9 "$victim"
wait "$job" || fail "the run that lost an actor exited $?: $(grep -v PMIX "$dir/k.err" | tail -5)"
grep -q "actor rank 2 sent nothing for 2 s" "$dir/k.err" || fail "no message about the lost actor"
[ "$(last_json "$dir/k.out" env_steps)" -ge 20000 ] || fail "the run that lost an actor stopped early"

# 3. refusals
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
echo ok

#!/usr/bin/env bash
# A registered env reaches every command through the registry alone: envs/combo (two discrete
# components and an aim) is listed by hsac --help, trains end to end with hsac train and learns
# its task, runs under hsac sweep and hsac bench env, and hsac plot draws its run.
# Usage: registry_env.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_registry_XXXXXX)
trap 'rm -rf "$dir"' EXIT
fail() {
    echo "FAIL: $*"
    exit 1
}
last_json() { tail -1 "$1" | grep -o "\"$2\":[^,}]*" | cut -d: -f2-; }

"$hsac" --help | grep -q '^  combo ' || fail "hsac --help does not list combo"
"$hsac" train --help | grep -q 'combo' || fail "hsac train --help does not list combo"
"$hsac" train --env combo --set total_env_steps=4000 --set eval_every=1000 --quiet --json --out "$dir/run" \
    > "$dir/train.out" 2>&1 || fail "train exited $?: $(tail -3 "$dir/train.out")"
rate=$(last_json "$dir/train.out" eval_goal_rate)
awk -v r="$rate" 'BEGIN { exit !(r >= 0.9) }' || fail "combo P(hit) after 4000 steps is $rate, expected >= 0.9"
head -1 "$dir/run/metrics.csv" | grep -q 'freq_0_2,freq_1_0,freq_1_1' || fail "metrics.csv lacks per-component frequencies"
"$hsac" plot "$dir/run" > "$dir/plot.out" 2>&1 || fail "plot exited $?: $(cat "$dir/plot.out")"
grep -q '</svg>' "$dir/run/plot.svg" || fail "no plot.svg"
"$hsac" bench env --env combo --envs 4 --reps 1 --rep-seconds 0.01 --json > "$dir/bench.out" 2>&1 ||
    fail "bench env exited $?"
[ "$(last_json "$dir/bench.out" env)" = '"combo"' ] || fail "bench env did not run combo"
"$hsac" sweep --env combo --seeds 0-1 --protocol preset --set total_env_steps=1500 --set eval_every=0 \
    --set final_eval_episodes=50 --jobs 2 --out "$dir/sw" --quiet --json > "$dir/sweep.out" 2>&1 ||
    fail "sweep exited $?: $(tail -3 "$dir/sweep.out")"
[ "$(last_json "$dir/sweep.out" n)" = 2 ] || fail "sweep did not report two seeds: $(tail -1 "$dir/sweep.out")"
grep -q 'P(hit)' "$dir/sw/table.md" || fail "the sweep table does not name the success metric"
echo "registry env: combo P(hit) $rate; listed, trained, plotted, benched and swept"

#!/usr/bin/env bash
# Bad input gets a message naming the problem and exit code 2, and writes nothing.
# Usage: cli_errors.sh path/to/hsac
set -uo pipefail
hsac=$(realpath "$1")
dir=$(mktemp -d /tmp/hsac_cli_XXXXXX)
trap 'rm -rf "$dir"' EXIT
fail=0
expect() {  # expect "what it must say" command...
    local want=$1
    shift
    local out rc
    out=$("$@" 2>&1)
    rc=$?
    if [ $rc -ne 2 ] || ! grep -q -- "$want" <<<"$out"; then
        echo "FAIL (rc $rc): $* -> $out"
        fail=1
    fi
}
expect "unknown config key 'nope'" "$hsac" train --env platform --set nope=1 --out "$dir/a"
expect "key 'gamma'" "$hsac" train --env platform --set gamma=2 --out "$dir/a"
expect "not one of" "$hsac" train --env platform --set weighting=best --out "$dir/a"
expect "env 'platform' declares no mirror symmetry" "$hsac" train --env platform --set mirror=1 --out "$dir/a"
expect "key 'actor_ema'" "$hsac" train --env platform --set actor_ema=-1 --out "$dir/a"
expect "unknown environment 'chess'" "$hsac" train --env chess --out "$dir/a"
expect "unknown preset" "$hsac" train --env goal --preset fastest --out "$dir/a"
expect "unknown option '--sed'" "$hsac" train --sed 3
expect "is not an integer" "$hsac" train --seed x
echo '{"gamma": 0.9, "batch": "big"}' > "$dir/bad.json"
expect "key 'batch'" "$hsac" train --env platform --config "$dir/bad.json" --out "$dir/a"
echo '{"gamma": 0.9,' > "$dir/broken.json"
expect "broken.json" "$hsac" train --env platform --config "$dir/broken.json" --out "$dir/a"
echo '{"env": "goal"}' > "$dir/other.json"
expect "written for env" "$hsac" train --env platform --config "$dir/other.json" --out "$dir/a"
expect "no checkpoint" "$hsac" train --resume "$dir/none"
expect "unknown environment 'chess'" "$hsac" rollout --env chess
expect "'greedy' is not heuristic, random or noop" "$hsac" rollout --env lunar --policy greedy
expect "platform has no heuristic controller (envs with one: hfo, lunar, walker" "$hsac" rollout --env platform
expect "episodes" "$hsac" rollout --env lunar --episodes 0
expect "envs" "$hsac" rollout --env lunar --envs 0
head -c 100 /dev/urandom > "$dir/garbage.bin"
expect "wrong magic" "$hsac" eval --checkpoint "$dir/garbage.bin"
expect "cannot open" "$hsac" eval --checkpoint "$dir/missing.bin"
expect "no run directory '$dir/none'" "$hsac" plot "$dir/none"
expect "RUN_DIR is required" "$hsac" plot
expect "no $dir/metrics.csv" "$hsac" plot "$dir"
mkdir "$dir/run"
printf 'env_steps,alpha_d\n1000,0.1,7\n' > "$dir/run/metrics.csv"
expect "run/metrics.csv: line 2" "$hsac" plot "$dir/run"
# sweeps side by side: of one env only, an odd window, a label per directory; a refusal writes nothing
mkdir -p "$dir/sw_lunar" "$dir/sw_walker"
echo '{"env": "lunar", "preset": "paper"}' > "$dir/sw_lunar/sweep_config.json"
echo '{"seeds": [{"seed": 0, "eval_return_mean": 200}]}' > "$dir/sw_lunar/sweep.json"
echo '{"env": "walker", "preset": "paper"}' > "$dir/sw_walker/sweep_config.json"
echo '{"seeds": [{"seed": 0, "eval_return_mean": 100}]}' > "$dir/sw_walker/sweep.json"
expect "sw_lunar/seed-0/metrics.csv: no eval_return_mean values" "$hsac" plot "$dir/sw_lunar" --out "$dir/cmp.svg"
mkdir -p "$dir/sw_lunar/seed-0" "$dir/sw_walker/seed-0"
printf 'env_steps,eval_return_mean,eval_goal_rate\n1000,-100,0\n2000,50,0.5\n3000,200,0.9\n' > "$dir/sw_lunar/seed-0/metrics.csv"
cp "$dir/sw_lunar/seed-0/metrics.csv" "$dir/sw_walker/seed-0/metrics.csv"
expect "compare sweeps of one env" "$hsac" plot "$dir/sw_lunar" "$dir/sw_walker" --out "$dir/cmp.svg"
expect "the window must be odd" "$hsac" plot "$dir/sw_lunar" --smooth 6 --out "$dir/cmp.svg"
expect "must be less than the window" "$hsac" plot "$dir/sw_lunar" --smooth 5 --order 5 --out "$dir/cmp.svg"
expect "2 labels for 1 sweep directories" "$hsac" plot "$dir/sw_lunar" --labels a,b --out "$dir/cmp.svg"
expect "an empty label" "$hsac" plot "$dir/sw_lunar" "$dir/sw_lunar" --labels a, --out "$dir/cmp.svg"
mkdir -p "$dir/sw_pendulum/seed-0"
echo '{"env": "pendulum", "preset": "default"}' > "$dir/sw_pendulum/sweep_config.json"
echo '{"seeds": [{"seed": 0, "eval_return_mean": -150}]}' > "$dir/sw_pendulum/sweep.json"
cp "$dir/sw_lunar/seed-0/metrics.csv" "$dir/sw_pendulum/seed-0/metrics.csv"
expect "pendulum has no success rate" "$hsac" plot "$dir/sw_pendulum" --y success --out "$dir/cmp.svg"
expect "no directory '$dir/nowhere'" "$hsac" plot "$dir/sw_lunar" --table "$dir/nowhere/t.md" --out "$dir/cmp.svg"
expect "only for sweep directories" "$hsac" plot "$dir/run" --smooth 5
[ ! -e "$dir/cmp.svg" ] || { echo "FAIL: a refused comparison wrote its SVG"; fail=1; }
# and one that works: the figure, the table file and the JSON line
out=$("$hsac" plot "$dir/sw_lunar" "$dir/sw_lunar" --table "$dir/cmp.md" --out "$dir/cmp.svg" --json 2>&1)
if [ $? -ne 0 ] || [ ! -s "$dir/cmp.svg" ] || ! grep -q "| $dir/sw_lunar | 1 | 200.0 |" "$dir/cmp.md" ||
    ! tail -n 1 <<<"$out" | grep -q '"curve_column":"eval_return_mean"'; then
    echo "FAIL: plot of two sweeps -> $out"
    fail=1
fi
# a diverging run (issue 13's settings) stops with exit 3, naming the update and the quantity
out=$("$hsac" train --env pendulum --set lr_critic=1 --set lr_actor=1 --set reward_scale=1e9 --set gamma=1 \
    --set tau=1 --set total_env_steps=4000 --quiet --out "$dir/div" 2>&1)
rc=$?
if [ $rc -ne 3 ] || ! grep -q "hsac train: diverged: .* at update [0-9]* (env steps [0-9]*)" <<<"$out"; then
    echo "FAIL (rc $rc): a diverging run -> $out"
    fail=1
fi
[ ! -e "$dir/div/summary.json" ] || { echo "FAIL: a diverged run wrote summary.json"; fail=1; }
[ ! -e "$dir/run/plot.svg" ] || { echo "FAIL: a refused plot wrote plot.svg"; fail=1; }
# issue 13 (1): an empty path or a forgotten value never writes into '/' or a folder named '--quiet'
# (should that regress, the tiny budget and the simulated full disk keep what it writes to lock files)
tiny=(--set total_env_steps=8 --set final_eval_episodes=1)
expect "option '--out' needs a non-empty DIR" env HSAC_FAULT_WRITE_AFTER=0 "$hsac" train "${tiny[@]}" --out ""
expect "option '--resume' needs a non-empty DIR" env HSAC_FAULT_WRITE_AFTER=0 "$hsac" train --resume ""
expect "option '--out' needs a non-empty DIR" env HSAC_FAULT_WRITE_AFTER=0 "$hsac" sweep --env platform \
    --seeds 0 --protocol preset "${tiny[@]}" --out ""
expect "option '--out' needs a value, not the option '--quiet'" env -C "$dir" "$hsac" train "${tiny[@]}" --out --quiet
[ ! -e "$dir/--quiet" ] || { echo "FAIL: --out --quiet created a folder named --quiet"; fail=1; }
expect "option '--config' needs a non-empty FILE" "$hsac" train --env platform --config=
(cd "$dir" && "$hsac" train --env platform --out=--x --stop-at -1 > /dev/null 2>&1)
[ ! -e "$dir/--x" ] || { echo "FAIL: --out=--x with a bad --stop-at created its directory"; fail=1; }
# (12) a refused command leaves nothing: not the default run directory, not config.json
(cd "$dir" && "$hsac" train --stop-at -1 > /dev/null 2>&1)
[ ! -e "$dir/runs" ] || { echo "FAIL: train --stop-at -1 left $(find "$dir/runs")"; fail=1; }
expect "key 'buffer' = 1000000000: the replay would need about" "$hsac" train --env platform \
    --set buffer=1000000000 --out "$dir/a"
# (11) unbounded inputs: a device, a directory, a big file and a 5 MB bad value are refused by name
expect "'/dev/zero' is not a regular file" "$hsac" eval --checkpoint /dev/zero
expect "is a directory" "$hsac" eval --checkpoint "$dir"
expect "is a directory" "$hsac" train --env platform --config "$dir" --out "$dir/a"
expect "is a directory" "$hsac" replay --env platform --traj "$dir" --episodes "$dir"
head -c 2000000 /dev/zero | tr '\0' ' ' > "$dir/big.json"
expect "big.json' has 2000000 bytes, more than" "$hsac" train --env platform --config "$dir/big.json" --out "$dir/a"
long=$(head -c 5000000 /dev/zero | tr '\0' 9)
for cmd in "train --env platform --set gamma=$long" "train --env platform --set $long=1" "train --seed x$long" \
           "train --$long" "train --env platform --set weighting=$long" "train --env $long" \
           "train --env platform --preset $long" "sweep --env platform --seeds $long" \
           "sweep --env platform --seeds 1-$long" "sweep --env platform --protocol $long"; do
    # shellcheck disable=SC2086
    n=$("$hsac" $cmd --out "$dir/a" 2>&1 | wc -c)
    [ "$n" -lt 400 ] || { echo "FAIL: hsac ${cmd:0:40}... echoed $n characters"; fail=1; }
done
# (14) duplicate keys, out-of-range integers, help on stderr without a command
echo '{"gamma": 0.9, "gamma": 0.8}' > "$dir/dup.json"
echo '{"seed": -1}' > "$dir/seed.json"
expect "key 'seed' must be an integer" "$hsac" train --env platform --config "$dir/seed.json" --out "$dir/a"
expect "duplicate key 'gamma'" "$hsac" train --env platform --config "$dir/dup.json" --out "$dir/a"
expect "'99999999999999999999' is out of range" "$hsac" train --seed 99999999999999999999
expect "usage: hsac <command>" "$hsac"
[ -z "$("$hsac" 2>/dev/null)" ] || { echo "FAIL: hsac without a command printed to stdout"; fail=1; }
"$hsac" --help | grep -c "usage: hsac <command>" > /dev/null || { echo "FAIL: hsac --help is not on stdout"; fail=1; }
"$hsac" train --help | grep -c -- "--preset NAME .*\[default: " > /dev/null || { echo "FAIL: no [default: X] in help"; fail=1; }
! "$hsac" train --help | grep -c "(default default)" > /dev/null || { echo "FAIL: help says (default default)"; fail=1; }
# every option's help starts in the same column
cols=$("$hsac" train --help | grep -E '^  --' | awk '{ match($0, /^  --[^ ]+( [A-Z=_]+)? +/); print RLENGTH }' | sort -u)
[ "$(wc -l <<<"$cols")" = 1 ] || { echo "FAIL: train --help columns are misaligned: $cols"; fail=1; }
"$hsac" train --help-keys | grep -c "gamma .*\[default: 0.9\]" > /dev/null || { echo "FAIL: --help-keys shows no default"; fail=1; }
"$hsac" train --env pendulum --preset rltools --help-keys | grep -c "defaults of pendulum, preset rltools" > /dev/null ||
    { echo "FAIL: --help-keys does not name its env and preset"; fail=1; }
expect "with --discrete 0 it takes one" "$hsac" bench update --discrete 0 --params 1,2
expect "bench update --hidden: not with --env" "$hsac" bench update --env drive --hidden 64
expect "bench update --preset: only with --env" "$hsac" bench update --preset default
expect "unknown preset" "$hsac" bench update --env drive --preset fastest
# an env's preset learner: its observation (59), action space and networks, in the first line
out=$("$hsac" bench update --env drive --reps 1 --rep-seconds 0.01 --json 2>&1) ||
    { echo "FAIL: bench update --env drive: $out"; fail=1; }
# (its two threads and bf16, or FP32 with the learner's note where the CPU lacks AVX512-BF16)
grep -q "drive preset default, discrete {2}; continuous {1, 1}, hidden 128 128, batch 128, single-pass critic, 2 threads" <<<"$out" &&
    { grep -q "2 threads, bf16 products" <<<"$out" || grep -q "precision=bf16 cannot run: .*uses FP32" <<<"$out"; } ||
    { echo "FAIL: bench update --env drive did not run the preset's learner (two threads, bf16): $out"; fail=1; }
out=$("$hsac" bench update --env pendulum --preset rltools --reps 1 --rep-seconds 0.01 2>&1) ||
    { echo "FAIL: bench update --env pendulum --preset rltools: $out"; fail=1; }
# its one update shard, and bf16 (or FP32 with the learner's note where the CPU lacks AVX512-BF16)
grep -q "pendulum preset rltools, .* 1 thread, " <<<"$out" &&
    { grep -q "1 thread, bf16 products" <<<"$out" || grep -q "precision=bf16 cannot run: .*uses FP32" <<<"$out"; } ||
    { echo "FAIL: bench update --env pendulum --preset rltools did not take its one shard and bf16: $out"; fail=1; }
# the trainer's one core (bench update has no trainer threads)
keys=$("$hsac" train --env pendulum --preset rltools --help-keys)
grep -qE "^  threads .*\[default: 1\]$" <<<"$keys" && grep -qE "^  precision .*\[default: bf16\]$" <<<"$keys" ||
    { echo "FAIL: the rltools preset lost threads=1 or precision=bf16"; fail=1; }
expect "'update_shards' = 65 is outside \[1, 64\]" "$hsac" bench update --threads 65 --reps 1 --rep-seconds 0.01
out=$("$hsac" bench update --env pendulum --preset rltools --shards 2 --threads 2 --precision fp32 --reps 1 \
    --rep-seconds 0.01 2>&1) || { echo "FAIL: bench update --env pendulum --shards 2: $out"; fail=1; }
grep -q "pendulum preset rltools, .* 2 threads, fp32" <<<"$out" ||
    { echo "FAIL: bench update --env pendulum: --shards, --threads or --precision lost to the preset: $out"; fail=1; }
# two discrete components: every row carries a valid choice of each (the address sanitizer's preset
# catches a buffer sized for one)
out=$("$hsac" bench update --env combo --reps 1 --rep-seconds 0.01 --threads 1 2>&1) ||
    { echo "FAIL: bench update --env combo: $out"; fail=1; }
grep -q "combo preset default, discrete {3, 2}" <<<"$out" || { echo "FAIL: bench update --env combo: $out"; fail=1; }
# (6) --resume takes no flag that cannot change, and no --set of a key that would change results
"$hsac" train --env platform --quiet --set total_env_steps=200 --set warmup_steps=100 \
    --set final_eval_episodes=2 --out "$dir/done" > /dev/null 2>&1 || { echo "FAIL: a tiny run failed"; fail=1; }
for f in "--seed 3" "--env goal" "--preset paper" "--out $dir/x" "--config $dir/dup.json"; do
    # shellcheck disable=SC2086
    expect "train --resume: ${f%% *} cannot change on resume" "$hsac" train --resume "$dir/done" $f
done
# held-out suites: an env without one, and a selector the env does not know
expect "env 'platform' has no held-out evaluation suite" "$hsac" eval --checkpoint "$dir/done/checkpoints/latest.bin" \
    --paths test
expect "--episodes does not apply" "$hsac" eval --checkpoint "$dir/done/checkpoints/latest.bin" \
    --paths test --episodes 3
expect "--seed needs --mode stochastic" "$hsac" eval --checkpoint "$dir/done/checkpoints/latest.bin" \
    --paths test --seed 3
expect "eval --trace: needs --paths WHICH" "$hsac" eval --checkpoint "$dir/done/checkpoints/latest.bin" \
    --trace "$dir/t.json"
[ ! -e "$dir/t.json" ] || { echo "FAIL: a refused eval wrote its trace"; fail=1; }
echo '{"kind": "hsac-suite-trace", "version": 1, "items": [{"course": {"x": [0], "y": [0], "half_width": 1}, "x": [1, 2], "y": [1]}]}' > "$dir/bad_trace.json"
expect "'y' has 1 values, not 2" "$hsac" plot "$dir/bad_trace.json"
[ ! -e "$dir/bad_trace.svg" ] || { echo "FAIL: a refused plot wrote bad_trace.svg"; fail=1; }
expect "is not a suite trace" "$hsac" plot "$dir/dup.json"
expect "train --resume: --set lr_actor would change the run" "$hsac" train --resume "$dir/done" --set lr_actor=1
expect "train --resume: --set actor_hidden would change the run" "$hsac" train --resume "$dir/done" \
    --set actor_hidden=8
# initial parameter policies of the wrong size are refused before the run directory exists
expect "init_params has 1 values for 3 continuous parameters" "$hsac" train --env platform --out "$dir/a" \
    --set init_params=0.5
expect "init_passthrough has 2 values, C x (obs + 1) = 30" "$hsac" train --env platform --out "$dir/a" \
    --set init_passthrough=1,2
# (16) the toy grid checks its input before the first of its 24 fits
touch "$dir/file"
expect "toy --alphas: -1 is out of range" timeout 10 "$hsac" toy --grid --alphas 0.5,-1
expect "toy --out '$dir/file': exists and is not a directory" timeout 10 "$hsac" toy --grid --out "$dir/file"
[ ! -e "$dir/a" ] || { echo "FAIL: a refused run created its directory"; fail=1; }
# a run directory is locked while it trains: a second train or resume in it is refused by name
"$hsac" train --env platform --quiet --set total_env_steps=100000000 --set checkpoint_every=100 \
    --out "$dir/busy" > /dev/null 2>&1 &
busy=$!
for _ in $(seq 1 2000); do [ -f "$dir/busy/checkpoints/latest.bin" ] && break; sleep 0.01; done
expect "another hsac train is running in '$dir/busy'" "$hsac" train --env platform --out "$dir/busy"
expect "another hsac train is running in '$dir/busy'" "$hsac" train --resume "$dir/busy"
kill -9 "$busy" 2>/dev/null
wait "$busy" 2>/dev/null
# ... and free again once it is gone (its checkpoint stays: a fresh run there is refused for that)
expect "already holds a run" "$hsac" train --env platform --out "$dir/busy"
exit $fail

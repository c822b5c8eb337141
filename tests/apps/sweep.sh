#!/usr/bin/env bash
# hsac sweep end to end, on a budget of a few seconds: a three-seed sweep writes its outputs; a rerun
# trains nothing; a lost summary retrains only that seed; a partial seed (hsac train --stop-at) is
# resumed and ends where an uninterrupted run does; a failing seed is reported while the others
# finish (exit 1); a changed configuration and bad input are refused (exit 2) before anything runs.
# Usage: sweep.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_sweep_XXXXXX)
trap 'rm -rf "$dir"' EXIT
out=$dir/sw
sets=(--set total_env_steps=600 --set warmup_steps=200 --set learning_starts=200 --set final_eval_episodes=20
      --set eval_every=0)
sweep=("$hsac" sweep --env platform --protocol preset "${sets[@]}" --jobs 2 --out "$out" --quiet --json)
fail() {
    echo "FAIL: $*"
    exit 1
}
# the mtimes (ns) of every seed's summary.json and train.log, one "path mtime" a line
snapshot() { stat -c '%n %.9Y' "$out"/seed-*/summary.json "$out"/seed-*/train.log 2>/dev/null | sort; }
# a key's value in the (flat) JSON object on a file's last line
last_json() { tail -1 "$1" | grep -o "\"$2\":[^,}]*" | cut -d: -f2-; }
now() { echo "$EPOCHREALTIME"; }
seconds() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }

# 1. a fresh sweep of seeds 0-2
t0=$(now)
"${sweep[@]}" --seeds 0-2 > "$dir/1.out" 2> "$dir/1.err" || fail "first sweep exited $? $(cat "$dir/1.err")"
t1=$(now)
for f in sweep.json table.md curve.svg sweep_config.json seed-0/summary.json seed-1/train.log seed-2/metrics.csv; do
    [ -s "$out/$f" ] || fail "no $out/$f"
done
[ "$(last_json "$dir/1.out" n)" = 3 ] || fail "n is not 3: $(tail -1 "$dir/1.out")"
for k in mean std ci95 metric env wall_s; do [ -n "$(last_json "$dir/1.out" "$k")" ] || fail "no $k in the JSON"; done
[ "$(last_json "$dir/1.out" metric)" = '"eval_return_mean"' ] || fail "platform's metric is not eval_return_mean"
grep -q "MP-DQN" "$out/table.md" || fail "table.md has no MP-DQN row"
grep -q "<polygon" "$out/curve.svg" || fail "curve.svg has no confidence band"
python3 - "$out/sweep.json" <<'PY' || fail "sweep.json"
import json, math, sys
j = json.load(open(sys.argv[1]))
rows, st = j["seeds"], j["stats"]["eval_return_mean"]
assert [r["seed"] for r in rows] == [0, 1, 2], rows
v = [r["metric"] for r in rows]
m = sum(v) / 3
s = math.sqrt(sum((x - m) ** 2 for x in v) / 2)
assert abs(st["mean"] - m) < 1e-12 and abs(st["std"] - s) < 1e-12, (st, m, s)
assert abs(st["ci95"] - 4.302652729749 * s / math.sqrt(3)) < 1e-9, st
assert j["config"]["protocol"] == "preset" and j["config"]["config"]["total_env_steps"] == 600
PY

# 2. a rerun trains nothing: no seed file touched, and fast
before=$(snapshot)
t2=$(now)
"${sweep[@]}" --seeds 0-2 > "$dir/2.out" 2> "$dir/2.err" || fail "rerun exited $? $(cat "$dir/2.err")"
t3=$(now)
[ "$(snapshot)" = "$before" ] || fail "the rerun touched a finished seed"
[ "$(last_json "$dir/2.out" n)" = 3 ] || fail "rerun: n is not 3"
[ "$(last_json "$dir/2.out" mean)" = "$(last_json "$dir/1.out" mean)" ] || fail "rerun: another mean"
fresh=$(seconds "$t0" "$t1") rerun=$(seconds "$t2" "$t3")
awk -v f="$fresh" -v r="$rerun" 'BEGIN { exit !(r < 2 && r < f) }' || fail "the rerun took $rerun s (the sweep $fresh s)"

# 3. a lost summary retrains that seed only (its final checkpoint has no evaluation to resume)
rm "$out/seed-1/summary.json"
"${sweep[@]}" --seeds 0-2 > "$dir/3.out" 2> "$dir/3.err" || fail "third sweep exited $? $(cat "$dir/3.err")"
after=$(snapshot)
[ "$(grep -v seed-1/ <<<"$after")" = "$(grep -v seed-1/ <<<"$before")" ] || fail "seeds 0 and 2 were rerun"
[ "$(grep seed-1/ <<<"$after")" != "$(grep seed-1/ <<<"$before")" ] || fail "seed 1 was not rerun"
[ "$(last_json "$dir/3.out" mean)" = "$(last_json "$dir/1.out" mean)" ] || fail "retrained seed 1 differs"

# 4. a partial seed resumes from its checkpoint (the log keeps its first part) and matches a whole run
common=(train --env platform --preset default --seed 3 --quiet --set threads=1 "${sets[@]}")
"$hsac" "${common[@]}" --out "$dir/ref" --json > "$dir/ref.out" 2>&1 || fail "reference run"
mkdir -p "$out/seed-3"
"$hsac" "${common[@]}" --set checkpoint_every=100 --stop-at 300 --out "$out/seed-3" > "$out/seed-3/train.log" 2>&1 ||
    fail "partial run"
echo "first part" >> "$out/seed-3/train.log"
"${sweep[@]}" --seeds 0-3 > "$dir/4.out" 2> "$dir/4.err" || fail "resuming sweep exited $? $(cat "$dir/4.err")"
grep -q "first part" "$out/seed-3/train.log" || fail "seed 3 was not resumed (its log was replaced)"
python3 - "$dir/ref.out" "$out/seed-3/summary.json" <<'PY' || fail "resumed seed 3 differs from the uninterrupted run"
import json, sys
a = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
b = json.load(open(sys.argv[2]))
for k in ("env_steps", "updates", "episodes", "eval_return_mean"):
    assert a[k] == b[k], (k, a[k], b[k])
PY
[ "$(last_json "$dir/4.out" n)" = 4 ] || fail "n is not 4 after the resume"

# 5. a failing seed is named with its log; the others are still reported; exit 1
mkdir -p "$out/seed-4/checkpoints"
head -c 64 /dev/urandom > "$out/seed-4/checkpoints/latest.bin"
"${sweep[@]}" --seeds 0-4 > "$dir/5.out" 2> "$dir/5.err"
rc=$?
[ $rc -eq 1 ] || fail "a failed seed gave exit $rc, not 1"
grep -q "seed 4 failed" "$dir/5.err" || fail "the failure is not named: $(cat "$dir/5.err")"
grep -q "magic" "$dir/5.err" || fail "the failed seed's log tail is not shown: $(cat "$dir/5.err")"
[ "$(last_json "$dir/5.out" n)" = 4 ] || fail "n is not 4 with seed 4 failed"
[ "$(last_json "$dir/5.out" failed)" = "[4]" ] || fail "failed is not [4]"
rm -rf "$out/seed-4"

# 6. refused before anything runs: exit 2, a message naming the problem, nothing written
before=$(snapshot)
expect() {  # expect "what it must say" command...
    local want=$1
    shift
    local text rc
    text=$("$@" 2>&1)
    rc=$?
    [ $rc -eq 2 ] && grep -q -- "$want" <<<"$text" || fail "(rc $rc) $* -> $text"
}
expect "gamma" "${sweep[@]}" --seeds 0-2 --set gamma=0.5
expect "\-\-env" "$hsac" sweep --env goal --protocol preset "${sets[@]}" --out "$out" --seeds 0-2
expect "\-\-protocol" "$hsac" sweep --env platform "${sets[@]}" --out "$out" --seeds 0-2
expect "runs backwards" "${sweep[@]}" --seeds 3-1
expect "is not a seed" "${sweep[@]}" --seeds 0-x
expect "out of range" "$hsac" sweep --env platform --protocol preset "${sets[@]}" --out "$out" --jobs 0
expect "unknown config key 'gama'" "$hsac" sweep --env platform --set gama=1 --out "$dir/new"
expect "unknown preset" "$hsac" sweep --env platform --preset fastest --out "$dir/new"
expect "\-\-out DIR is required" "$hsac" sweep --env platform
expect "\-\-env NAME is required" "$hsac" sweep --out "$dir/new"
[ ! -e "$dir/new" ] || fail "a refused sweep created its directory"
[ "$(snapshot)" = "$before" ] || fail "a refused sweep touched a seed"
# the default protocol: the preset's budget where MP-DQN has no published result (platform's default,
# mpdqn, is the "--protocol" refusal above)
"$hsac" sweep --env pendulum --seeds 0 --set total_env_steps=400 --set warmup_steps=200 --set learning_starts=200 \
    --set eval_every=0 --set final_eval_episodes=2 --jobs 1 --out "$dir/pend" --quiet > /dev/null 2>&1 ||
    fail "a pendulum sweep with the default protocol exited $?"
grep -q '"protocol": *"preset"' "$dir/pend/sweep_config.json" || fail "pendulum's default protocol is not preset"
help=$("$hsac" sweep --help) || fail "sweep --help exited $?"
for opt in env seeds preset protocol set out jobs threads-per-job quiet json; do
    grep -q -- "--$opt " <<<"$help" || fail "--help does not list --$opt"
done
echo "sweep: fresh $fresh s, rerun $rerun s: ok"

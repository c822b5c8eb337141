#!/usr/bin/env bash
# A run directory that cannot lose work or lie (issue 13): a run's own config.json reproduces it;
# --resume records the budget it changes; --stop-at and a killed default run leave a checkpoint to
# resume from, and checkpoints change no result; a killed writer's temporaries are removed; a budget
# that ends before learning starts is warned about; progress on a pipe is plain lines.
# Usage: run_dirs.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_rundirs_XXXXXX)
trap 'rm -rf "$dir"' EXIT
status=0
fail() {  # reports and goes on, so that every defect a binary has is listed
    echo "FAIL: $*"
    status=1
}
small=(--set total_env_steps=2000 --set warmup_steps=400 --set learning_starts=400 --set eval_every=1000
       --set eval_episodes=5 --set final_eval_episodes=10)
# the summaries in two files, equal but for wall times and rates
same_summary() {
    python3 - "$1" "$2" <<'PY'
import json, sys
try:
    a, b = (json.loads(open(p).read().splitlines()[-1]) for p in sys.argv[1:3])
except (IndexError, ValueError) as e:
    sys.exit(f"no summary to compare: {e}")
timing = lambda k: k.endswith("_s") or k.endswith("_per_s") or k == "overlap_ratio"
diff = {k: (a.get(k), b.get(k)) for k in set(a) | set(b) if not timing(k) and a.get(k) != b.get(k)}
sys.exit(f"summaries differ: {diff}" if diff else 0)
PY
}

# (5) train --config DIR/config.json reproduces the run: its env, preset and seed too
"$hsac" train --env pendulum --preset rltools --seed 3 "${small[@]}" --set gamma=0.95 --quiet --json \
    --out "$dir/r1" > "$dir/r1.out" 2>&1 || fail "train r1: $(tail -3 "$dir/r1.out")"
"$hsac" train --config "$dir/r1/config.json" --quiet --json --out "$dir/r2" > "$dir/r2.out" 2>&1 ||
    fail "train --config r1/config.json: $(tail -3 "$dir/r2.out")"
same_summary "$dir/r1.out" "$dir/r2.out" || fail "a run's config.json does not reproduce it"
grep -q '"seed": 3' "$dir/r2/config.json" || fail "the seed of --config was dropped"
grep -q '"preset": "rltools"' "$dir/r2/config.json" || fail "the preset of --config was dropped"
# ... the flags go over the file, and the file's env must agree with --env
"$hsac" train --config "$dir/r1/config.json" --seed 4 --set total_env_steps=8 --quiet --out "$dir/r3" \
    > /dev/null 2>&1 || fail "train --config ... --seed 4"
grep -q '"seed": 4' "$dir/r3/config.json" || fail "--seed does not go over the --config file"
out=$("$hsac" train --config "$dir/r1/config.json" --env platform --out "$dir/r4" 2>&1)
[ $? = 2 ] && grep -q "written for env" <<<"$out" || fail "a --config of another env was not refused: $out"

# (6) --resume --set of a budget is recorded in config.json
"$hsac" train --resume "$dir/r1" --set total_env_steps=2400 --quiet > /dev/null 2>&1 || fail "resume with a budget"
grep -q '"total_env_steps": 2400' "$dir/r1/config.json" || fail "the resumed budget is not in config.json"
# ... and in metrics.csv: rows of the first part under 2000, the resumed part's under 2400
col=$(head -1 "$dir/r1/metrics.csv" | tr ',' '\n' | grep -n '^total_env_steps$' | cut -d: -f1)
budgets=$(tail -n +2 "$dir/r1/metrics.csv" | cut -d, -f"$col" | sort -u | tr '\n' ' ')
[ "$budgets" = "2000 2400 " ] || fail "metrics.csv records the budgets as '$budgets', expected '2000 2400 '"
# ... and adds no checkpoint at the end of the old budget: the end's of each part, nothing between
ckpts=$(ls "$dir/r1/checkpoints" | grep '^ckpt-' | sort -V | tr '\n' ' ')
[ "$ckpts" = "ckpt-2000.bin ckpt-2400.bin " ] || fail "checkpoints after a resume with a larger budget: $ckpts"

# (7) --stop-at leaves a checkpoint that --resume continues to the uninterrupted run's result
"$hsac" train --env platform "${small[@]}" --quiet --json --out "$dir/full" > "$dir/full.out" 2>&1 ||
    fail "the uninterrupted run"
"$hsac" train --env platform "${small[@]}" --quiet --stop-at 1200 --out "$dir/part" > /dev/null 2>&1 ||
    fail "train --stop-at 1200"
[ -f "$dir/part/checkpoints/latest.bin" ] || fail "--stop-at wrote no checkpoint"
"$hsac" train --resume "$dir/part" --quiet --json > "$dir/part.out" 2>&1 || fail "resume after --stop-at"
same_summary "$dir/full.out" "$dir/part.out" || fail "stop-at and resume differ from the uninterrupted run"
# checkpoints by wall time (as often as the progress hook allows) change no result
"$hsac" train --env platform "${small[@]}" --set checkpoint_every_s=0.001 --quiet --json --out "$dir/often" \
    > "$dir/often.out" 2>&1 || fail "train with checkpoint_every_s"
same_summary "$dir/full.out" "$dir/often.out" || fail "wall-time checkpoints changed the result"
# a killed default run (checkpoint_every=0) can be resumed: checkpoint_every_s writes one meanwhile
"$hsac" train --env platform --quiet --set total_env_steps=100000000 --set checkpoint_every_s=1 \
    --out "$dir/killed" > /dev/null 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -f "$dir/killed/checkpoints/latest.bin" ] && break; sleep 0.05; done
kill -9 "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
[ -f "$dir/killed/checkpoints/latest.bin" ] || fail "a default run wrote no checkpoint in 30 s"

# (9) temporaries of a killed writer are removed when a run resumes; resuming adds no checkpoint
sleep 0 &
dead=$!
wait "$dead"
touch "$dir/full/checkpoints/latest.bin.tmp.$dead" "$dir/full/summary.json.tmp.$dead"
"$hsac" train --resume "$dir/full" --quiet > /dev/null 2>&1 || fail "resume of a finished run"
stray=$(find "$dir/full" -name "*.tmp.*")
[ -z "$stray" ] || fail "stale temporaries left: $stray"
before=$(ls "$dir/killed/checkpoints" 2>/dev/null | grep -c '^ckpt-')
"$hsac" train --resume "$dir/killed" --stop-at 1 --quiet > /dev/null 2>&1 || fail "resume of the killed run"
after=$(ls "$dir/killed/checkpoints" 2>/dev/null | grep -c '^ckpt-')
[ "$after" -le 3 ] && [ "$after" -ge "$before" ] || fail "checkpoints/ holds $after numbered checkpoints"

# (13) a budget that ends before learning starts, or is rounded up, is said on stderr and in summary.json
"$hsac" train --env platform --set total_env_steps=995 --set final_eval_episodes=5 --quiet --json \
    --out "$dir/none" > "$dir/none.out" 2> "$dir/none.err" || fail "train total_env_steps=995"
grep -q "ends before learning starts" "$dir/none.err" || fail "no warning on stderr: $(cat "$dir/none.err")"
grep -q "rounded up to 1000" "$dir/none.err" || fail "no rounding note on stderr: $(cat "$dir/none.err")"
grep -q "ends before learning starts" "$dir/none/summary.json" || fail "no warning in summary.json"
grep -q '"warnings": \[\]' "$dir/full/summary.json" || fail "a normal run's summary.json has no empty warnings"

# (15) progress on a pipe: plain lines, one per evaluation, no carriage return
"$hsac" train --env platform "${small[@]}" --out "$dir/piped" > /dev/null 2> "$dir/piped.err" || fail "piped run"
! grep -q $'\r' "$dir/piped.err" || fail "progress on a pipe uses carriage returns"
[ "$(grep -c '^\[platform\] ' "$dir/piped.err")" = 2 ] || fail "not one progress line per evaluation: $(cat "$dir/piped.err")"
# ... and for hsac sweep: a plain line as each seed ends
"$hsac" sweep --env platform --seeds 0-1 --protocol preset "${small[@]}" --jobs 2 --out "$dir/sweep" \
    > /dev/null 2> "$dir/sweep.err" || fail "piped sweep: $(cat "$dir/sweep.err")"
! grep -q $'\r' "$dir/sweep.err" || fail "sweep progress on a pipe uses carriage returns"
[ "$(grep -c '^\[sweep platform\] ' "$dir/sweep.err")" = 2 ] || fail "not one sweep line per seed: $(cat "$dir/sweep.err")"
[ $status = 0 ] && echo "run directories: reproduce, resume, checkpoints, warnings and piped progress as they should"
exit $status

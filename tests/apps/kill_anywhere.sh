#!/usr/bin/env bash
# Kill-anywhere: hsac train is SIGKILLed at KILLS random moments (inside checkpoint writes too: it
# checkpoints every few ticks) and resumed each time; the run directory it ends with must equal an
# uninterrupted run's: summary.json and metrics.csv cell for cell (wall times and speeds aside), the
# same files (no temporaries, no extra checkpoints), and the same final trainer state (summary's
# state_hash). Usage: kill_anywhere.sh path/to/hsac [KILLS] [SEED]
set -uo pipefail
hsac=$1
kills=${2:-20}
RANDOM=${3:-1}
dir=$(mktemp -d /tmp/hsac_killany_XXXXXX)
[ -n "${KEEP:-}" ] || trap 'rm -rf "$dir"' EXIT
fail() {
    echo "FAIL: $*"
    exit 1
}
args=(--env platform --seed 3 --quiet --set total_env_steps=12000 --set warmup_steps=500 --set learning_starts=500
      --set checkpoint_every=200 --set eval_every=500 --set eval_episodes=20 --set final_eval_episodes=50)
"$hsac" train "${args[@]}" --out "$dir/full" > "$dir/full.log" 2>&1 || fail "uninterrupted run exited $?"
# the killed run: first killed inside a checkpoint write for certain (every atomic write pauses
# halfway through its temporary file), then at random moments, resumed after every kill
HSAC_FAULT_WRITE_PAUSE_MS=400 "$hsac" train "${args[@]}" --out "$dir/killed" > "$dir/k0.log" 2>&1 &
pid=$!
# the run is frozen (SIGSTOP) before its directory is looked at, so the write seen in progress is the
# write the kill lands in: looked at while running, a write can finish between the look and the kill
caught=
for _ in $(seq 1 3000); do  # up to 30 s on a loaded machine
    if [ -f "$dir/killed/checkpoints/latest.bin" ] && kill -STOP "$pid" 2>/dev/null; then
        if ls "$dir/killed/checkpoints/"*.tmp.* > /dev/null 2>&1; then
            caught=1
            break
        fi
        kill -CONT "$pid"
    fi
    sleep 0.01
done
[ -n "$caught" ] || fail "no checkpoint write was caught in progress"
kill -9 "$pid"
wait "$pid" 2>/dev/null
"$hsac" train --resume "$dir/killed" --quiet > "$dir/k0r.log" 2>&1 &
pid=$!
done_kills=1
for k in $(seq 1 "$kills"); do
    sleep "$(printf "0.%02d" $((RANDOM % 30 + 5)))"
    if kill -9 "$pid" 2>/dev/null; then done_kills=$((done_kills + 1)); fi
    wait "$pid" 2>/dev/null
    [ -f "$dir/killed/summary.json" ] && break
    if [ -f "$dir/killed/checkpoints/latest.bin" ]; then
        "$hsac" train --resume "$dir/killed" --quiet > "$dir/k$k.log" 2>&1 &
    else  # killed before its first checkpoint: nothing to resume, start again
        rm -rf "$dir/killed"
        "$hsac" train "${args[@]}" --out "$dir/killed" > "$dir/k$k.log" 2>&1 &
    fi
    pid=$!
done
wait "$pid" 2>/dev/null
[ -f "$dir/killed/summary.json" ] || "$hsac" train --resume "$dir/killed" --quiet > "$dir/last.log" 2>&1 ||
    fail "the last resume exited $?: $(tail -3 "$dir/last.log")"
[ "$done_kills" -ge "$((kills / 2))" ] || fail "only $done_kills kills landed before the run finished; nothing much tested"
python3 - "$dir/full" "$dir/killed" <<'PY' || exit 1
import csv, json, os, sys
a, b = sys.argv[1:3]
timing = {"wall_s", "env_steps_per_s", "updates_per_s", "env_s", "learn_s", "eval_s", "checkpoint_s",
          "train_loop_s", "overlap_ratio"}
sa, sb = (json.load(open(os.path.join(d, "summary.json"))) for d in (a, b))
diff = [k for k in set(sa) | set(sb) if k not in timing and sa.get(k) != sb.get(k)]
if diff: sys.exit("FAIL: summary.json differs in " + ", ".join(f"{k}: {sa.get(k)} vs {sb.get(k)}" for k in diff))
ra, rb = (list(csv.DictReader(open(os.path.join(d, "metrics.csv")))) for d in (a, b))
if len(ra) != len(rb): sys.exit(f"FAIL: metrics.csv has {len(rb)} rows, the uninterrupted run {len(ra)}")
for i, (x, y) in enumerate(zip(ra, rb)):
    d = {k: (x[k], y.get(k)) for k in x if k not in timing and x[k] != y.get(k)}
    if d: sys.exit(f"FAIL: metrics.csv row {i + 1} differs: {d}")
fa, fb = (sorted(os.path.relpath(os.path.join(r, f), d) for r, _, fs in os.walk(d) for f in fs) for d in (a, b))
if fa != fb: sys.exit(f"FAIL: the files differ: {sorted(set(fa) ^ set(fb))}")
print(f"kill-anywhere: identical to the uninterrupted run ({len(ra)} metrics rows, state {sb.get('state_hash')})")
PY
echo "($done_kills kills)"

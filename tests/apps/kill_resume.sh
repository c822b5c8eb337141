#!/usr/bin/env bash
# A run killed with SIGKILL (possibly mid-checkpoint) resumes from its last checkpoint and ends with
# the same evaluation as an uninterrupted run of the same seed (the trainer is deterministic).
# Usage: kill_resume.sh path/to/hsac
set -euo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_kill_XXXXXX)
trap 'rm -rf "$dir"' EXIT
# small enough for the sanitizer presets (ASan runs it about 30x slower than Release)
args=(--env platform --seed 7 --quiet --set total_env_steps=3000 --set warmup_steps=500 --set learning_starts=500
      --set checkpoint_every=250 --set eval_every=0 --set final_eval_episodes=50 --set threads=2)
"$hsac" train "${args[@]}" --out "$dir/full" --json | tail -1 > "$dir/full.json"
"$hsac" train "${args[@]}" --out "$dir/killed" > /dev/null 2>&1 &
pid=$!
# wait for a few checkpoints, then kill without warning
for _ in $(seq 1 400); do
    n=$(ls "$dir/killed/checkpoints" 2>/dev/null | grep -c '^ckpt-' || true)
    [ "$n" -ge 2 ] && break
    sleep 0.02
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
[ -f "$dir/killed/checkpoints/latest.bin" ] || { echo "no checkpoint was written before the kill"; exit 1; }
[ ! -f "$dir/killed/summary.json" ] || { echo "the run finished before it was killed; nothing tested"; exit 1; }
"$hsac" train --resume "$dir/killed" --quiet --json | tail -1 > "$dir/resumed.json"
python3 - "$dir/full.json" "$dir/resumed.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for k in ("env_steps", "updates", "episodes", "eval_return_mean", "eval_return_std"):
    if a[k] != b[k]:
        sys.exit(f"resumed run differs in {k}: {a[k]} vs {b[k]}")
print("killed and resumed run matches the uninterrupted one:", {k: b[k] for k in ("env_steps", "eval_return_mean")})
PY

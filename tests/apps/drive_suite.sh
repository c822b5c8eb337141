#!/usr/bin/env bash
# An env's held-out suite at the end of training: a finished drive run's summary.json holds its final
# policy's suite summary ("suite": the test paths), the same numbers `hsac eval --paths test` gives
# from its last checkpoint; a run stopped early (--stop-at) has none; `hsac sweep` tabulates them.
# Usage: drive_suite.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_drive_suite_XXXXXX)
trap 'rm -rf "$dir"' EXIT
fail() {
    echo "FAIL: $*"
    exit 1
}
tiny=(--set total_env_steps=600 --set warmup_steps=300 --set learning_starts=300 --set eval_every=0
    --set final_eval_episodes=2 --set num_envs=2 --set batch=16 --set threads=1)
"$hsac" train --env drive "${tiny[@]}" --quiet --stop-at 300 --out "$dir/run" > "$dir/stop.out" 2>&1 ||
    fail "train --stop-at exited $?: $(tail -3 "$dir/stop.out")"
[ ! -e "$dir/run/summary.json" ] || ! grep -q '"suite"' "$dir/run/summary.json" ||
    fail "a run stopped early ran the held-out suite"
"$hsac" train --resume "$dir/run" --quiet > "$dir/train.out" 2>&1 ||
    fail "train --resume exited $?: $(tail -3 "$dir/train.out")"
grep -q '^held-out suite (test): completion_rate ' "$dir/train.out" || fail "train printed no suite line: $(cat "$dir/train.out")"
python3 - "$dir/run/summary.json" <<'PY' > "$dir/suite.txt" || fail "summary.json has no suite: $(cat "$dir/run/summary.json")"
import json, sys
s = json.load(open(sys.argv[1]))["suite"]
assert s["paths"] == "test", s
print(" ".join("%s=%r" % (k, s[k]) for k in sorted(s) if k != "paths"))
PY
"$hsac" eval --checkpoint "$dir/run/checkpoints/latest.bin" --paths test --json > "$dir/eval.out" 2>&1 ||
    fail "eval --paths exited $?: $(tail -3 "$dir/eval.out")"
python3 - "$dir/eval.out" "$dir/suite.txt" <<'PY' || fail "the summary's suite differs from hsac eval --paths test"
import json, sys
e = json.loads(open(sys.argv[1]).read().splitlines()[-1])
got = " ".join("%s=%r" % (k, e[k]) for k in sorted(e) if k not in ("paths", "env", "items"))
want = open(sys.argv[2]).read().strip()
assert got == want, (got, want)
PY
"$hsac" sweep --env drive --seeds 0-1 --protocol preset "${tiny[@]}" --jobs 2 --out "$dir/sw" --quiet > "$dir/sweep.out" 2>&1 ||
    fail "sweep exited $?: $(tail -3 "$dir/sweep.out")"
grep -q '^## Held-out suite (`test`' "$dir/sw/table.md" || fail "the sweep table has no held-out section"
grep -q '^| mean ± 95% CI | ' "$dir/sw/table.md" || fail "the sweep table's held-out section has no mean row"
python3 -c 'import json, sys; assert json.load(open(sys.argv[1]))["stats"]["suite"]["completion_rate"]["n"] == 2' \
    "$dir/sw/sweep.json" || fail "sweep.json has no suite statistics over the two seeds"
echo "drive suite: $(cat "$dir/suite.txt")"

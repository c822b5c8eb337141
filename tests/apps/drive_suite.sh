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
    --set final_eval_episodes=2 --set num_envs=2 --set batch=16 --set threads=1 --set buffer=2000)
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
# the suite with sampled actions: a seed's draws are the same every time, and the line says how it drove
ck="$dir/run/checkpoints/latest.bin"
for k in 1 2; do
    "$hsac" eval --checkpoint "$ck" --paths 0-3 --mode stochastic --seed 7 --json > "$dir/sto$k.out" 2>&1 ||
        fail "eval --paths --mode stochastic exited $?: $(tail -3 "$dir/sto$k.out")"
done
cmp -s "$dir/sto1.out" "$dir/sto2.out" || fail "two stochastic suites of one seed differ"
"$hsac" eval --checkpoint "$ck" --paths 0-3 --mode stochastic --seed 8 --json > "$dir/sto8.out" 2>&1 ||
    fail "eval --paths --mode stochastic --seed 8 exited $?"
python3 - "$dir/sto1.out" "$dir/sto8.out" <<'PY' || fail "another seed drew the same actions"
import json, sys
a, b = (json.loads(open(p).read().splitlines()[-1])["items"] for p in sys.argv[1:3])
assert a != b, "seeds 7 and 8 drove the same lines"
PY
grep -q '^drive paths 0-3 (stochastic, seed 7): completion_rate ' "$dir/sto1.out" ||
    fail "the stochastic suite's line does not say so: $(tail -2 "$dir/sto1.out")"
"$hsac" eval --checkpoint "$ck" --paths 0-3 --json > "$dir/det.out" 2>&1 || fail "eval --paths 0-3 exited $?"
python3 - "$dir/sto1.out" "$dir/det.out" <<'PY' || fail "the stochastic suite's JSON is not that of sampled actions"
import json, sys
s, d = (json.loads(open(p).read().splitlines()[-1]) for p in sys.argv[1:3])
assert s["mode"] == "stochastic" and s["seed"] == 7 and "mode" not in d, (s.get("mode"), d.get("mode"))
# sampled actions drive other lines than the argmax and the mean (the hand-brake steps at least)
assert [i["hb_steps"] for i in s["items"]] != [i["hb_steps"] for i in d["items"]], "no draw changed anything"
PY
# a policy judged under other env options (eval --set env.NAME=V): the sampled suite again with the
# hand brake forced off, named in the output; only env options, in their ranges, and nothing written
"$hsac" eval --checkpoint "$ck" --paths 0-3 --mode stochastic --seed 7 --set env.hand_brake=0 --json \
    > "$dir/off.out" 2>&1 || fail "eval --set env.hand_brake=0 exited $?: $(tail -3 "$dir/off.out")"
grep -q '^env options changed from the policy.s: hand_brake=0$' "$dir/off.out" ||
    fail "eval --set does not say what it changed: $(head -2 "$dir/off.out")"
python3 - "$dir/sto1.out" "$dir/off.out" <<'PY' || fail "eval --set env.hand_brake=0 did not drive without the hand brake"
import json, sys
on, off = (json.loads(open(p).read().splitlines()[-1]) for p in sys.argv[1:3])
assert off["env_options_set"] == {"hand_brake": 0.0}, off.get("env_options_set")
assert "env_options_set" not in on
assert sum(i["hb_steps"] for i in on["items"]) > 0 and all(i["hb_steps"] == 0 for i in off["items"])
PY
for bad in "tau=0.01|is not an env option" "env.hand_brake=3|env.hand_brake = 3 is outside [0, 1]" \
    "env.wings=1|unknown option 'env.wings' of env drive" "env.hand_brake|is not env.NAME=VALUE"; do
    "$hsac" eval --checkpoint "$ck" --paths 0-3 --set "${bad%%|*}" --trace "$dir/bad.json" > "$dir/bad.out" 2>&1
    rc=$?
    [ $rc = 2 ] && grep -qF "${bad#*|}" "$dir/bad.out" ||
        fail "eval --set ${bad%%|*}: exit $rc, $(tail -1 "$dir/bad.out")"
    [ ! -e "$dir/bad.json" ] || fail "a refused eval --set wrote its trace"
done
"$hsac" sweep --env drive --seeds 0-1 --protocol preset "${tiny[@]}" --jobs 2 --out "$dir/sw" --quiet > "$dir/sweep.out" 2>&1 ||
    fail "sweep exited $?: $(tail -3 "$dir/sweep.out")"
grep -q '^## Held-out suite (`test`' "$dir/sw/table.md" || fail "the sweep table has no held-out section"
grep -q '^| mean ± 95% CI | ' "$dir/sw/table.md" || fail "the sweep table's held-out section has no mean row"
python3 -c 'import json, sys; assert json.load(open(sys.argv[1]))["stats"]["suite"]["completion_rate"]["n"] == 2' \
    "$dir/sw/sweep.json" || fail "sweep.json has no suite statistics over the two seeds"
echo "drive suite: $(cat "$dir/suite.txt")"

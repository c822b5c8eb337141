#!/usr/bin/env bash
# Model selection (select_paths): refused settings (exit 2, nothing written); a run's select.csv
# rows from select_from on (the final one's alone when select_from is past the budget), the selected policy the latest of the best rows, its file's hash that of
# the row, summary.json's suite that of the selected policy (as `hsac eval --policy selected.bin
# --paths test` gives it) beside the final weights'; a run stopped, with a row written after its
# checkpoint, resumed to the same files as the uninterrupted run; a resumed run whose best policy
# file was replaced by another valid one refused (exit 2), naming the file, writing nothing; an
# averaged actor (actor_ema) evaluated and selected in place of the actor, training untouched.
# Usage: drive_select.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_drive_select_XXXXXX)
trap 'rm -rf "$dir"' EXIT
fail() {
    echo "FAIL: $*"
    exit 1
}
tiny=(--set total_env_steps=1200 --set warmup_steps=300 --set learning_starts=300 --set eval_every=300
    --set eval_episodes=1 --set final_eval_episodes=2 --set num_envs=2 --set batch=16 --set threads=1
    --set select_paths=3 --set select_from=600 --set buffer=2000)

same_suite() {  # same_suite EVAL_JSON_OUTPUT SUMMARY_JSON KEY: hsac eval's last line equals summary[KEY]
    python3 - "$@" <<'PY'
import json, sys
e = json.loads(open(sys.argv[1]).read().splitlines()[-1])
s = json.load(open(sys.argv[2]))[sys.argv[3]]
for k, v in s.items():
    if k != "paths":
        assert e[k] == v, (k, e[k], v)
PY
}
refused() {  # refused "what" "expected message" args...
    local what=$1 msg=$2
    shift 2
    "$hsac" train "$@" --quiet --out "$dir/bad" > "$dir/bad.out" 2>&1
    local rc=$?
    [ $rc -eq 2 ] || fail "$what: exit $rc, not 2: $(tail -2 "$dir/bad.out")"
    grep -q "$msg" "$dir/bad.out" || fail "$what: message lacks '$msg': $(cat "$dir/bad.out")"
    [ ! -e "$dir/bad" ] || fail "$what: wrote $dir/bad"
}
refused "an env without a validation set" "has no validation items" --env platform --set select_paths=3
refused "paths in the training pool" "clear of the training pool" --env drive --set select_paths=3 --set select_first=998
refused "paths reaching the test stream" "clear of the training pool" --env drive --set select_paths=3 \
    --set select_first=2147483646
refused "too many paths" "is outside \[0, 10000\]" --env drive --set select_paths=10001

"$hsac" train --env drive "${tiny[@]}" --quiet --out "$dir/a" > "$dir/a.out" 2>&1 ||
    fail "train exited $?: $(tail -3 "$dir/a.out")"
grep -q '^selected the policy of env step 1200 (completion_rate ' "$dir/a.out" ||
    fail "train printed no selection line: $(cat "$dir/a.out")"
grep -q '^the final weights (test): completion_rate ' "$dir/a.out" || fail "no final-weights line: $(cat "$dir/a.out")"
python3 - "$dir/a" <<'PY' || fail "select.csv, selected.bin or summary.json is wrong"
import csv, hashlib, json, sys, os
d = sys.argv[1]
rows = list(csv.DictReader(open(d + "/select.csv")))
assert [int(r["env_steps"]) for r in rows] == [600, 900, 1200], rows
assert all(r["policy"] and r["best"] in ("0", "1") and float(r["seconds"]) > 0 for r in rows), rows
top = max(float(r["completion_rate"]) for r in rows)
want = max(int(r["env_steps"]) for r in rows if float(r["completion_rate"]) == top)
s = json.load(open(d + "/summary.json"))
assert s["selected"]["env_steps"] == want and s["selected"]["paths"] == "1000000-1000002", s["selected"]
assert s["selected"]["completion_rate"] == top, s["selected"]
assert "suite" in s and "suite_final" in s, s.keys()
def fnv(b):
    h = 0xcbf29ce484222325
    for x in b:
        h = ((h ^ x) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return "%016x" % h
sel = open(d + "/selected.bin", "rb").read()
assert sel == open(d + "/selected/%d.bin" % want, "rb").read()
assert fnv(sel) == [r for r in rows if int(r["env_steps"]) == want][0]["policy"]
for r in rows:
    p = d + "/selected/%s.bin" % r["env_steps"]
    assert (r["best"] == "1") == os.path.exists(p), (r, p)
PY
"$hsac" eval --policy "$dir/a/selected.bin" --paths test --json > "$dir/eval.out" 2>&1 ||
    fail "eval --policy selected.bin exited $?: $(tail -3 "$dir/eval.out")"
same_suite "$dir/eval.out" "$dir/a/summary.json" suite || fail "summary.json's suite is not the selected policy's"

# stopped at 750 (its checkpoint after the row of 600), a row of a later step written before a crash
"$hsac" train --env drive "${tiny[@]}" --quiet --stop-at 750 --out "$dir/b" > "$dir/b.out" 2>&1 ||
    fail "train --stop-at exited $?: $(tail -3 "$dir/b.out")"
[ "$(tail -n +2 "$dir/b/select.csv" | cut -d, -f1 | tr '\n' ' ')" = "600 " ] ||
    fail "the stopped run's rows: $(cat "$dir/b/select.csv")"
cp -r "$dir/b" "$dir/c"
# as if a best of step 1050 had been written after the checkpoint: its row, its file, selected.bin
grep '^1200,' "$dir/a/select.csv" | sed 's/^1200,/1050,/' >> "$dir/b/select.csv"
cp "$dir/a/selected/1200.bin" "$dir/b/selected/1050.bin"
cp --remove-destination "$dir/a/selected/1200.bin" "$dir/b/selected.bin"  # a new file, as atomic_link makes
"$hsac" train --resume "$dir/b" --quiet --stop-at 800 > "$dir/b1.out" 2>&1 ||
    fail "train --resume --stop-at exited $?: $(tail -3 "$dir/b1.out")"
cmp -s "$dir/b/selected.bin" "$dir/b/selected/600.bin" ||
    fail "after the resume selected.bin is not the best kept row's policy (600)"
"$hsac" train --resume "$dir/b" --quiet > "$dir/b2.out" 2>&1 || fail "train --resume exited $?: $(tail -3 "$dir/b2.out")"
same_rows() {  # select.csv of two runs, but for the seconds each row took
    python3 - "$1" "$2" <<'PY'
import csv, sys
a, b = ([{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(open(p))] for p in sys.argv[1:])
assert a == b, (a, b)
PY
}
same_rows "$dir/a/select.csv" "$dir/b/select.csv" || fail "the resumed select.csv differs"
cmp -s "$dir/a/selected.bin" "$dir/b/selected.bin" || fail "the resumed run selected another policy"
python3 -c 'import json,sys; a,b=(json.load(open(p))["selected"]["select_s"] for p in sys.argv[1:]); assert b > 0.5 * a, (a, b)' \
    "$dir/a/summary.json" "$dir/b/summary.json" || fail "the resumed run's select_s lost its first segment"
python3 -c 'import json,sys; a,b=(json.load(open(p))["suite"] for p in sys.argv[1:]); assert a==b,(a,b)' \
    "$dir/a/summary.json" "$dir/b/summary.json" || fail "the resumed run's suite differs"

# a valid policy file of another step in place of the best row's: refused, nothing written
cp "$dir/a/selected/1200.bin" "$dir/c/selected/600.bin"
cp "$dir/c/select.csv" "$dir/c.csv"
cp "$dir/c/summary.json" "$dir/c.json"
"$hsac" train --resume "$dir/c" --quiet > "$dir/c.out" 2>&1
rc=$?
[ $rc -eq 2 ] || fail "resume with a replaced policy file: exit $rc, not 2: $(tail -3 "$dir/c.out")"
grep -q "selected/600.bin'.*hash" "$dir/c.out" || fail "the message does not name the file: $(cat "$dir/c.out")"
cmp -s "$dir/c.csv" "$dir/c/select.csv" || fail "the refused resume rewrote select.csv"
cmp -s "$dir/c.json" "$dir/c/summary.json" || fail "the refused resume rewrote summary.json"
# select_from past the budget: the final evaluation selects, the final weights
"$hsac" train --env drive "${tiny[@]}" --set select_from=5000 --quiet --out "$dir/late" > "$dir/late.out" 2>&1 ||
    fail "train with select_from past the budget exited $?: $(tail -3 "$dir/late.out")"
[ "$(tail -n +2 "$dir/late/select.csv" | cut -d, -f1 | tr '\n' ' ')" = "1200 " ] ||
    fail "select_from past the budget: rows $(cat "$dir/late/select.csv")"
cmp -s "$dir/late/selected.bin" "$dir/late/selected/1200.bin" || fail "select_from past the budget: not the final weights"

# actor_ema: at rate 1 the average is the actor (the same rows and policy files); at another rate
# training is untouched (the same metrics but for evaluations and timings) while every evaluated
# policy is the average, and `hsac eval --checkpoint` reads the average as the run's final suite did
"$hsac" train --env drive "${tiny[@]}" --set actor_ema=1 --quiet --out "$dir/e1" > "$dir/e1.out" 2>&1 ||
    fail "train with actor_ema=1 exited $?: $(tail -3 "$dir/e1.out")"
same_rows "$dir/a/select.csv" "$dir/e1/select.csv" || fail "actor_ema=1 changed select.csv"
cmp -s "$dir/a/selected.bin" "$dir/e1/selected.bin" || fail "actor_ema=1 selected another policy"
"$hsac" train --env drive "${tiny[@]}" --set actor_ema=0.05 --quiet --out "$dir/e2" > "$dir/e2.out" 2>&1 ||
    fail "train with actor_ema=0.05 exited $?: $(tail -3 "$dir/e2.out")"
python3 - "$dir/a" "$dir/e2" <<'PY' || fail "actor_ema=0.05 changed training or evaluated the actor"
import csv, sys
a, e = sys.argv[1:]
def training(d):
    return [{k: v for k, v in r.items() if not (k.startswith("eval_") or k == "wall_s" or k.endswith("_per_s"))}
            for r in csv.DictReader(open(d + "/metrics.csv"))]
assert training(a) == training(e)
def evals(d):
    return [r["eval_return_mean"] for r in csv.DictReader(open(d + "/metrics.csv"))]
assert evals(a) != evals(e), "the evaluations read the actor, not the average"
pa, pe = ([r["policy"] for r in csv.DictReader(open(d + "/select.csv"))] for d in (a, e))
assert len(pa) == len(pe) and all(x != y for x, y in zip(pa, pe)), (pa, pe)
PY
"$hsac" eval --checkpoint "$dir/e2/checkpoints/latest.bin" --paths test --json > "$dir/e2.eval" 2>&1 ||
    fail "eval --checkpoint of the actor_ema run exited $?: $(tail -3 "$dir/e2.eval")"
same_suite "$dir/e2.eval" "$dir/e2/summary.json" suite_final ||
    fail "hsac eval --checkpoint does not read the averaged actor"
refused "an actor_ema out of range" "actor_ema" --env drive --set actor_ema=1.5

# a sweep tabulates the selected policies' suite and the final weights' beside it
"$hsac" sweep --env drive --seeds 0-1 --protocol preset "${tiny[@]}" --jobs 2 --out "$dir/sw" --quiet > "$dir/sw.out" 2>&1 ||
    fail "sweep exited $?: $(tail -3 "$dir/sw.out")"
grep -q "policy selected on validation paths" "$dir/sw/table.md" || fail "the sweep table has no selected section"
grep -q "each seed's final weights, beside the selected policy" "$dir/sw/table.md" ||
    fail "the sweep table has no final-weights section"
grep -q "^Selected at env step: seed 0 [0-9]*; seed 1 [0-9]*;" "$dir/sw/table.md" || fail "no selected steps line"
python3 -c 'import json, sys; s = json.load(open(sys.argv[1]))["stats"]; assert s["suite"]["completion_rate"]["n"] == 2 and s["suite_final"]["completion_rate"]["n"] == 2' \
    "$dir/sw/sweep.json" || fail "sweep.json lacks the suite or suite_final statistics"
echo "drive select: $(tail -n +2 "$dir/a/select.csv" | cut -d, -f1,2 | tr '\n' ' ')"

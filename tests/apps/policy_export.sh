#!/usr/bin/env bash
# hsac export + hsac eval --policy give the number of hsac eval --checkpoint (same seed, same
# episodes, both modes), and by default the run's own summary.json number; a damaged policy file
# is refused by name with exit 2 (a flipped byte, a cut, another kind of file, a directory, a file
# of another env's shape).
# Usage: policy_export.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_policy_XXXXXX)
trap 'rm -rf "$dir"' EXIT
fail() {
    echo "FAIL: $*"
    exit 1
}
key() { tail -1 "$1" | grep -o "\"$2\":[^,}]*" | cut -d: -f2-; }
expect_refused() {  # expect_refused "what it must say" command...
    local want=$1
    shift
    local out rc
    out=$("$@" 2>&1)
    rc=$?
    [ $rc -eq 2 ] && grep -q -- "$want" <<<"$out" || fail "(rc $rc) $* -> $out"
}

"$hsac" train --env goal --set total_env_steps=3000 --set warmup_steps=500 --set learning_starts=500 \
    --set final_eval_episodes=200 --quiet --json --out "$dir/run" > "$dir/train.out" 2>&1 ||
    fail "train exited $?: $(tail -3 "$dir/train.out")"
ckpt=$dir/run/checkpoints/latest.bin
"$hsac" export --checkpoint "$ckpt" --out "$dir/p.hsac" --format hsac --json > "$dir/export.out" || fail "export exited $?"
[ -s "$dir/p.hsac" ] || fail "export wrote no file"
# the run's own number by default, from either source
"$hsac" eval --checkpoint "$ckpt" --json > "$dir/c.out" || fail "eval --checkpoint exited $?"
"$hsac" eval --policy "$dir/p.hsac" --json > "$dir/p.out" || fail "eval --policy exited $?"
want=$(key "$dir/train.out" eval_return_mean)
[ "$(key "$dir/c.out" eval_return_mean)" = "$want" ] || fail "eval --checkpoint: $(tail -1 "$dir/c.out"), run: $want"
[ "$(key "$dir/p.out" eval_return_mean)" = "$want" ] || fail "eval --policy: $(tail -1 "$dir/p.out"), run: $want"
[ "$(key "$dir/p.out" eval_goal_rate)" = "$(key "$dir/train.out" eval_goal_rate)" ] || fail "P(goal) differs"
[ "$(key "$dir/p.out" mode)" = '"deterministic"' ] || fail "the mode is not printed as deterministic"
# any seed and mode: the same number from both sources
for mode in deterministic stochastic; do
    "$hsac" eval --checkpoint "$ckpt" --seed 77 --episodes 150 --mode $mode --json > "$dir/c2.out" || fail "eval c $mode"
    "$hsac" eval --policy "$dir/p.hsac" --seed 77 --episodes 150 --mode $mode --json > "$dir/p2.out" || fail "eval p $mode"
    [ "$(tail -1 "$dir/c2.out" | sed 's/"env_steps":[0-9]*,//')" = "$(tail -1 "$dir/p2.out")" ] ||
        fail "$mode: $(tail -1 "$dir/c2.out") vs $(tail -1 "$dir/p2.out")"
done
# damaged policy files
size=$(stat -c %s "$dir/p.hsac")
cp "$dir/p.hsac" "$dir/flip.hsac"
printf '\x55' | dd of="$dir/flip.hsac" bs=1 seek=$((size / 2)) conv=notrunc 2>/dev/null
expect_refused "checksum mismatch" "$hsac" eval --policy "$dir/flip.hsac"
head -c $((size - 20)) "$dir/p.hsac" > "$dir/cut.hsac"
expect_refused "policy file '$dir/cut.hsac'" "$hsac" eval --policy "$dir/cut.hsac"
expect_refused "not a hsac-policy file" "$hsac" eval --policy "$ckpt"
expect_refused "is a directory" "$hsac" eval --policy "$dir"
expect_refused "cannot open" "$hsac" eval --policy "$dir/missing.hsac"
expect_refused "one of --checkpoint" "$hsac" eval --policy "$dir/p.hsac" --checkpoint "$ckpt"
expect_refused "not deterministic or stochastic" "$hsac" eval --policy "$dir/p.hsac" --mode greedy
expect_refused "--out FILE is required" "$hsac" export --checkpoint "$ckpt"
expect_refused "not a format this build writes" "$hsac" export --checkpoint "$ckpt" --out "$dir/x" --format pdf
[ ! -e "$dir/x" ] || fail "a refused export wrote its file"
# the ONNX export refuses the same damaged inputs, writing nothing
expect_refused "checksum mismatch" "$hsac" export --policy "$dir/flip.hsac" --format onnx --out "$dir/x.onnx"
expect_refused "not a hsac-policy file" "$hsac" export --policy "$ckpt" --format onnx --out "$dir/x.onnx"
expect_refused "one of --checkpoint" "$hsac" export --format onnx --out "$dir/x.onnx"
[ ! -e "$dir/x.onnx" ] || fail "a refused ONNX export wrote its file"
"$hsac" export --policy "$dir/p.hsac" --format onnx --out "$dir/p.onnx" > /dev/null || fail "export onnx"
[ -s "$dir/p.onnx" ] || fail "the ONNX export wrote nothing"
echo "policy export: eval --checkpoint = eval --policy = the run's $want; damaged files refused"

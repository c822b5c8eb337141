#!/usr/bin/env bash
# hsac export --format onnx: the graph passes onnx's checker, and a numpy evaluation of it on 1000
# observations agrees with the C API's deterministic actions (discrete exactly, continuous to 1e-5),
# for trained Platform policies (plain, radial flows; both sources, checkpoint and policy file) and
# synthetic ones of every other representation and option (passthrough, tanh and leaky ReLU, two
# discrete components, conditioned heads, continuous only).
# Usage: onnx_export.sh path/to/hsac path/to/capi_act_dump path/to/capi_make_policy
set -uo pipefail
hsac=$1
dump=$2
make_policy=$3
here=$(cd "$(dirname "$0")" && pwd)
dir=$(mktemp -d /tmp/hsac_onnx_XXXXXX)
trap 'rm -rf "$dir"' EXIT
fail() {
    echo "FAIL: $*"
    exit 1
}
/usr/bin/python3 - "$dir/obs.f32" <<'PY' || fail "numpy observations"
import sys, numpy as np
np.random.default_rng(7).normal(0, 1.5, size=(1000, 9)).astype(np.float32).tofile(sys.argv[1])
PY
for variant in plain flows; do
    set_flows=()
    [ $variant = flows ] && set_flows=(--set flows=2)
    "$hsac" train --env platform --set total_env_steps=2000 --set warmup_steps=500 --set learning_starts=500 \
        --set final_eval_episodes=20 "${set_flows[@]}" --quiet --out "$dir/$variant" > "$dir/train.out" 2>&1 ||
        fail "train $variant exited $?: $(tail -3 "$dir/train.out")"
    ckpt=$dir/$variant/checkpoints/latest.bin
    "$hsac" export --checkpoint "$ckpt" --out "$dir/$variant.hsac" > /dev/null || fail "export hsac"
    "$hsac" export --policy "$dir/$variant.hsac" --format onnx --out "$dir/$variant.onnx" --json > "$dir/x.out" ||
        fail "export --policy --format onnx: $(cat "$dir/x.out")"
    "$hsac" export --checkpoint "$ckpt" --format onnx --out "$dir/$variant.c.onnx" > /dev/null || fail "export onnx"
    cmp -s "$dir/$variant.onnx" "$dir/$variant.c.onnx" || fail "$variant: the two sources give different graphs"
    mkdir -p "$dir/acts_$variant"
    "$dump" "$dir/$variant.hsac" "$dir/obs.f32" 1000 "$dir/acts_$variant" || fail "act_dump $variant"
    /usr/bin/python3 "$here/onnx_eval.py" "$dir/$variant.onnx" "$dir/obs.f32" 1000 9 "$dir/acts_$variant" ||
        fail "$variant: the ONNX graph disagrees with the C API"
done
"$make_policy" "$dir" > "$dir/synthetic.txt" || fail "make_policy"
while read -r name obs; do
    /usr/bin/python3 -c "import sys, numpy as np; np.random.default_rng(3).normal(0, 1.5, size=(1000, $obs)).astype(np.float32).tofile(sys.argv[1])" "$dir/$name.f32" || fail "numpy"
    "$hsac" export --policy "$dir/$name.hsac" --format onnx --out "$dir/$name.onnx" > /dev/null || fail "export $name"
    mkdir -p "$dir/acts_$name"
    "$dump" "$dir/$name.hsac" "$dir/$name.f32" 1000 "$dir/acts_$name" || fail "act_dump $name"
    /usr/bin/python3 "$here/onnx_eval.py" "$dir/$name.onnx" "$dir/$name.f32" 1000 "$obs" "$dir/acts_$name" ||
        fail "$name: the ONNX graph disagrees with the C API"
done < "$dir/synthetic.txt"
[ "$(wc -l < "$dir/synthetic.txt")" -eq 4 ] || fail "make_policy wrote $(wc -l < "$dir/synthetic.txt") policies, not 4"
echo "onnx_export: ok"

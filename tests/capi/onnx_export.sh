#!/usr/bin/env bash
# hsac export --format onnx: the graph passes onnx's checker, and a numpy evaluation of it on 1000
# observations agrees with the C API's deterministic actions (discrete exactly, continuous to 1e-5),
# for a Platform policy and one with radial flows; both sources (checkpoint, policy file) export.
# Usage: onnx_export.sh path/to/hsac path/to/capi_act_dump
set -uo pipefail
hsac=$1
dump=$2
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
echo "onnx_export: ok"

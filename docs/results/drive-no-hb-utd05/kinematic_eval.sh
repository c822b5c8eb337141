#!/usr/bin/env bash
# the ablation's and the default's selected policies (trained in the spec's car) on the test suite in
# the car with kinematic_low_speed=1, beside their own numbers: hsac eval --set (writes kinematic_eval.txt)
set -eu
D=$(cd "$(dirname "$0")" && pwd); H=${HSAC:-/work/main/build/bin/hsac}
line() {  # label, policy
    local a b
    a=$("$H" eval --policy "$2" --paths test --json | tail -1)
    b=$("$H" eval --policy "$2" --paths test --set env.kinematic_low_speed=1 --json | tail -1)
    /usr/bin/python3 - "$1" "$a" "$b" <<'PY'
import json, sys
a, b = json.loads(sys.argv[2]), json.loads(sys.argv[3])
t = lambda x: "finished" if x["test_track_finished"] else "not"
print(f"{sys.argv[1]:<24} test paths {100 * a['completion_rate']:3.0f} % -> {100 * b['completion_rate']:3.0f} %"
      f"   track {t(a)} -> {t(b)}")
PY
}
{
    echo "policy                   spec's car -> kinematic_low_speed=1"
    for s in 0 1 2 3 4; do line "hand brake off, seed $s" /work/exp/nohb/sw/seed-$s/selected.bin; done
    for s in 0 1 2 3 4; do line "the default, seed $s" /work/exp/utd/sweep/seed-$s/selected.bin; done
} > "$D/kinematic_eval.txt"

#!/usr/bin/env bash
# collect.sh SWEEP DEST [BASE]: copies a five-seed drive sweep (SWEEP/seed-N, SWEEP/table.md, sweep.json, curve)
# into DEST with each selected policy's test suite (test_paths.txt), its misses (misses.py), its
# hairpins (hairpins.py: how many passed at a crawl), how close to the edge it drives (edge.py), and
# prints the table rows against BASE's seeds (a collected sweep; default: the twelfth session's
# default, drive-mirror-tau002)
set -eu
S=$1; D=$2; R=${3:-$(cd "$(dirname "$0")/.." && pwd)/drive-mirror-tau002}; R=$(cd "$R" && pwd)
H=/work/main/build/bin/hsac; T=$(mktemp -d); U=$(cd "$(dirname "$0")/.." && pwd)
E=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$D"; D=$(cd "$D" && pwd)
: > "$D/misses.txt"; : > "$D/crawl.txt"; : > "$D/edge.txt"
cp "$S"/{table.md,sweep.json,sweep_config.json,curve.svg} "$D/"
for s in 0 1 2 3 4; do
    src=$S/seed-$s
    mkdir -p "$D/seed-$s"; cp "$src"/{config.json,metrics.csv,select.csv,summary.json} "$D/seed-$s/"
    "$H" eval --policy "$src/selected.bin" --paths test --trace $T/t$s.json > "$D/seed-$s/test_paths.txt"
    /usr/bin/python3 "$U/drive-select-past-end/misses.py" $T/t$s.json "seed $s" >> "$D/misses.txt"
    /usr/bin/python3 "$U/drive-no-hb-utd05/hairpins.py" $T/t$s.json > $T/h$s.txt
    echo "seed $s: hairpins passed $(grep -c ': passed' $T/h$s.txt), failed or not reached $(grep -vc ': passed' $T/h$s.txt), passed at a crawl (slowest < 1 m/s) $(grep ': passed' $T/h$s.txt | awk '{for(i=1;i<=NF;i++) if($i=="min") if($(i+1)<1) c++} END{print c+0}')" >> "$D/crawl.txt"
    (cd $T && "$E/edge.py" t$s.json | sed "s/^t$s.json/seed $s/") >> "$D/edge.txt"
done
/usr/bin/python3 - "$D" "$R" <<'PY'
import json, sys
D, R = sys.argv[1:3]
for s in range(5):
    a = json.load(open(f"{D}/seed-{s}/summary.json"))
    b = json.load(open(f"{R}/seed-{s}/summary.json"))["suite"]
    x, f = a["suite"], a["suite_final"]
    t = lambda x: "–" if x["mean_completion_time_s"] is None else f"{x['mean_completion_time_s']:.1f} s"
    tr = lambda x: (f"finished, {x['test_track_time_s']:.1f} s" if x["test_track_finished"] else "not")
    print(f"| {s} | {100*x['completion_rate']:.0f} % ({100*f['completion_rate']:.0f} %) | "
          f"{100*b['completion_rate']:.0f} % | {t(x)} / {t(b)} | {tr(x)} ({'finished' if f['test_track_finished'] else 'not'}) | "
          f"{'finished' if b['test_track_finished'] else 'not'} | {100*x['straight_hand_brake_rate']:.1f} % | "
          f"{100*x['hairpin_hand_brake_rate']:.0f} % | {100*a['selected']['completion_rate']:.0f} ({a['selected']['env_steps']/1e6:.2f}M) |")
PY
rm -r $T

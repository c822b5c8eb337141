#!/usr/bin/env bash
# copies the new default's ablation (seeds 0-3 from /work/exp/abl2/sw, seed 4 from its own sweep sw4)
# into this directory with each policy's test suite, its misses (misses.py) and its hairpins
# (hairpins.py), and prints the table rows against the new default (drive-mirror-tau002)
set -eu
D=$(cd "$(dirname "$0")" && pwd); R=$D/../drive-mirror-tau002; H=/work/main/build/bin/hsac; T=$(mktemp -d)
: > "$D/misses.txt"; : > "$D/crawl.txt"
for s in 0 1 2 3 4; do
    src=/work/exp/abl2/sw/seed-$s; [ $s = 4 ] && src=/work/exp/abl2/sw4/seed-4
    mkdir -p "$D/seed-$s"; cp "$src"/{config.json,metrics.csv,select.csv,summary.json} "$D/seed-$s/"
    "$H" eval --policy "$src/selected.bin" --paths test --trace $T/t$s.json > "$D/seed-$s/test_paths.txt"
    /usr/bin/python3 "$D/../drive-select-past-end/misses.py" $T/t$s.json "seed $s" >> "$D/misses.txt"
    "$D/../drive-no-hb-utd05/hairpins.py" $T/t$s.json > $T/h$s.txt
    echo "seed $s: hairpins passed $(grep -c ': passed' $T/h$s.txt), failed or not reached $(grep -vc ': passed' $T/h$s.txt), passed at a crawl (slowest < 1 m/s) $(grep ': passed' $T/h$s.txt | awk '{for(i=1;i<=NF;i++) if($i=="min") if($(i+1)<1) c++} END{print c+0}')" >> "$D/crawl.txt"
done
cp /work/exp/abl2/sw/sweep_config.json "$D/"
/usr/bin/python3 - "$D" "$R" <<'PY'
import json, re, sys
D, R = sys.argv[1:3]
rows = [l for l in open(D + "/misses.txt")]
for s in range(5):
    a = json.load(open(f"{D}/seed-{s}/summary.json"))
    b = json.load(open(f"{R}/seed-{s}/summary.json"))["suite"]
    m = [l for l in rows if l.split()[1] == str(s)]
    tight = sum(1 for l in m if float(re.search(r"R_min +([0-9.inf]+)", l).group(1)) <= 6.0)
    stalls = sum(1 for l in m if l.split()[3] == "stalled")
    t = lambda x: "–" if x["mean_completion_time_s"] is None else f"{x['mean_completion_time_s']:.1f} s"
    x = a["suite"]
    print(f"| {s} | {100*x['completion_rate']:.0f} % ({100*a['suite_final']['completion_rate']:.0f} %) | "
          f"{100*b['completion_rate']:.0f} % | {t(x)} / {t(b)} | "
          f"{'finished' if x['test_track_finished'] else 'not'} / {'finished' if b['test_track_finished'] else 'not'} | "
          f"{tight} of {len(m)} ({stalls}) |")
PY
rm -r $T

#!/usr/bin/env bash
# copies the finished ablation seeds into docs/results/drive-no-hb-utd05/ with their test traces' misses
set -u
D=/work/main/docs/results/drive-no-hb-utd05; mkdir -p $D; cd /work/exp/nohb/sw
for s in 0 1 2 3 4; do
    [ -f seed-$s/summary.json ] || continue
    mkdir -p $D/seed-$s; cp seed-$s/{config.json,metrics.csv,select.csv,summary.json} $D/seed-$s/
    /work/exp/nohb/hsac eval --policy seed-$s/selected.bin --paths test --trace /tmp/nohb/t$s.json > $D/seed-$s/test_paths.txt 2>&1
    /usr/bin/python3 /work/main/docs/results/drive-select-past-end/misses.py /tmp/nohb/t$s.json "seed $s"
done > $D/misses.txt
cp sweep_config.json $D/
/usr/bin/python3 - $D <<'PY'
import json, sys
D = sys.argv[1]; ref = "/work/main/docs/results/drive-utd05"
rows = [l.split() for l in open(D + "/misses.txt")]
for s in range(5):
    try: a = json.load(open(f"{D}/seed-{s}/summary.json"))["suite"]
    except FileNotFoundError: continue
    b = json.load(open(f"{ref}/seed-{s}/summary.json"))["suite"]
    m = [r for r in rows if r[1] == str(s)]
    hp = sum(1 for r in m if float(r[7]) <= 6.0)
    t = lambda x: "–" if x["mean_completion_time_s"] is None else f"{x['mean_completion_time_s']:.1f} s"
    print(f"| {s} | {100*a['completion_rate']:.0f} % | {100*b['completion_rate']:.0f} % | {t(a)} / {t(b)} | "
          f"{'finished' if a['test_track_finished'] else 'not'} / {'finished' if b['test_track_finished'] else 'not'} | {hp} of {len(m)} |")
PY

#!/usr/bin/env bash
# the hairpins of the test suite (R 4-6 m) as the ablation's and the default's selected policies take
# them: passed (15 m past its end) or failed, the passed ones taken at a crawl (slowest speed under
# 1 m/s), and their median slowest speed and steps within 15 m (hairpins.py on each policy's trace). Writes crawl.txt and hairpins-seed-2.txt beside this script.
set -eu
D=$(cd "$(dirname "$0")" && pwd); T=$(mktemp -d)
summ() {  # label, hairpins.py output
    /usr/bin/python3 - "$1" "$2" <<'PY'
import re, statistics, sys
lines = open(sys.argv[2]).read().splitlines()
rows = [l for l in lines if ": passed" in l]
miss = len(lines) - len(rows)
v = [float(re.search(r"speed min +([0-9.]+)", l).group(1)) for l in rows]
st = [int(re.search(r"([0-9]+) steps", l).group(1)) for l in rows]
print(f"{sys.argv[1]:<26} passed {len(rows):2d} (failed or not reached {miss:2d}), of those at a crawl {sum(x < 1 for x in v):2d},"
      f" slowest median {statistics.median(v):4.1f} m/s, steps median {statistics.median(st):3.0f}")
PY
}
for s in 0 1 2 3 4; do
    /work/exp/nohb/hsac eval --policy /work/exp/nohb/sw/seed-$s/selected.bin --paths test --trace $T/n$s.json > /dev/null
    "$D/hairpins.py" $T/n$s.json > $T/n$s.txt
    [ $s = 2 ] && cp $T/n$s.txt "$D/hairpins-seed-2.txt"
    summ "hand brake off, seed $s" $T/n$s.txt
done > "$D/crawl.txt"
for s in 0 1 2 3 4; do
    /work/exp/utd/hsac eval --policy /work/exp/utd/sweep/seed-$s/selected.bin --paths test --trace $T/d$s.json > /dev/null
    "$D/hairpins.py" $T/d$s.json > $T/d$s.txt
    summ "the default, seed $s" $T/d$s.txt
done >> "$D/crawl.txt"
rm -r "$T"

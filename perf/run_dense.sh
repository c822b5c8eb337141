#!/usr/bin/env bash
# Runs `hsac bench dense` on the issue's five shapes and writes one CSV row per shape (medians of
# --reps, with ranges) under perf/results/<machine>-<isa>/dense.csv, headed by the commit, compiler
# and flags. Usage: perf/run_dense.sh [build-dir]   (a Release build; default build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
machine=$(lscpu | awk -F: '/Model name/ {gsub(/^ +| +$/, "", $2); gsub(/ /, "_", $2); print $2; exit}')
isa=$(grep -q avx512f /proc/cpuinfo && echo avx512 || echo avx2)
out=perf/results/${machine}-${isa}
mkdir -p "$out"
tmp=$(mktemp)
{
    echo "# commit $(git rev-parse --short HEAD), $(g++ --version | head -1), flags -O3 -march=native -ffp-contract=off"
    echo "# $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ), load $(cut -d' ' -f1-3 /proc/loadavg); medians of 5, [min,max] of the 5"
    echo "batch,in,out,ours_fwd,ours_fwd_lo,ours_fwd_hi,ours_prepacked_fwd,ours_bwd,ours_bwd_lo,ours_bwd_hi,ours_fwd_us,ours_prepacked_fwd_us,eigen_fwd,eigen_bwd,openblas_fwd,openblas_bwd,libxsmm_fwd,libxsmm_bwd,peak"
    for s in "256 256 256" "1024 256 256" "256 12 256" "256 256 3" "1 256 256"; do
        set -- $s
        "$build/bin/hsac" bench dense --batch "$1" --in "$2" --out "$3" --reps 5 --json | tail -1 | python3 -c '
import json, sys
d = json.loads(sys.stdin.read())
g = lambda k: d.get(k, float("nan"))
print(",".join(str(x) for x in [d["batch"], d["in"], d["out"], g("ours_fwd_gflops"), g("ours_fwd_gflops_range")[0], g("ours_fwd_gflops_range")[1],
      g("ours_prepacked_fwd_gflops"), g("ours_bwd_gflops"), g("ours_bwd_gflops_range")[0], g("ours_bwd_gflops_range")[1], g("ours_fwd_us"), g("ours_prepacked_fwd_us"),
      g("eigen_fwd_gflops"), g("eigen_bwd_gflops"), g("openblas_fwd_gflops"), g("openblas_bwd_gflops"), g("libxsmm_fwd_gflops"), g("libxsmm_bwd_gflops"), g("peak_gflops")]))'
    done
} > "$tmp"
mv "$tmp" "$out/dense.csv"
cat "$out/dense.csv"

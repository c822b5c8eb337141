#!/usr/bin/env bash
# Learner updates/s of hsac beside the same update in PyTorch (perf/baselines/torch_update.py) and in
# libtorch C++ (perf/baselines/libtorch/torch_update.cpp), run one after another in this one
# invocation with the same shapes, and the ratios hsac/PyTorch and hsac/libtorch as a markdown table.
#
#   perf/baselines/compare_update.sh [--batch 256] [--hidden 256,256] [--reps 5] [--updates N]
#                                    [--skip-two-threads] [--skip-torch] [--jobs 1] [--glibc-malloc-defaults]
#                                    [--json]
#   RLTOOLS_DIR=/path/to/rl-tools perf/baselines/compare_update.sh ...   # also the RLtools peers
#
# OpenBLAS: this machine's environment sets OPENBLAS_CORETYPE=Haswell and OPENBLAS_L2_SIZE, which
# pin OpenBLAS (and with it Debian's PyTorch and libtorch) to AVX2 kernels. Every process here runs
# with both removed (env -u), so OpenBLAS picks its own kernels for this CPU; the table names the core
# each baseline ran (openblas_get_corename). hsac does not use OpenBLAS.
#
# RLtools (RLTOOLS_DIR set to an RLtools source tree you obtained; nothing is downloaded): the
# continuous SAC update of perf/baselines/rltools/sac_update.cpp (obs 9, 3 continuous actions, the
# same hidden widths and batch, compiled per size into build-rltools/) beside `hsac bench update
# --discrete 0 --params 3` in fp32 and bf16, one thread; and RLtools' own Pendulum SAC example beside
# `hsac train --env pendulum --preset rltools` (one core, as the example runs; bf16 products where
# the CPU has AVX512-BF16), wall seconds per run over seeds 0-9.
#
# The update (CleanRL's SAC structure, `hsac bench update --single-pass`): obs 9, K = 3 discrete
# actions with one continuous parameter each; twin critics Q1, Q2 and their Polyak targets; a
# tanh-squashed Gaussian actor with the exact discrete expectation and entropy; two temperatures.
# Per update, at batch B: 8 network forwards (actor on s' and on s, both targets on s', both critics
# on the stored action and on the actor's action) and 5 network backwards (both critics for the
# critic loss; both critics and the actor for the policy loss), three Adam steps, one Polyak step —
# 0.64 GFLOP for 2×256 at batch 256 in all three implementations.
#
# Configurations: one thread (hsac --threads 1; torch threads 1, OPENBLAS_NUM_THREADS=1) and two
# cores (hsac --threads 2; for PyTorch and libtorch both "torch threads 1, OPENBLAS_NUM_THREADS=2" and
# "torch threads 2, OPENBLAS_NUM_THREADS=1" are run and the faster is reported, named in the table;
# both OpenMP and OpenBLAS at 2 oversubscribes the 2 cores and is about 3× slower).
#
# Allocator: libtorch allocates every activation and gradient afresh; with glibc's default malloc
# tuning the 256 KiB blocks are returned to the kernel (trim/munmap) and page-faulted back on every
# update, which cost the fresh C++ process ~40 % (58 vs 100 updates/s). All three processes are
# therefore run with MALLOC_MMAP_THRESHOLD_=32 MiB and MALLOC_TRIM_THRESHOLD_=256 MiB (hsac's
# update does not allocate); --glibc-malloc-defaults runs them without.
#
# Needs: build/bin/hsac (the release build), /usr/bin/python3 with python3-torch, libtorch-dev and
# cmake (the libtorch baseline is built into build-libtorch/ on first use). None of this is needed
# by the normal build or the tests: this is a manual perf tool.
set -euo pipefail
cd "$(dirname "$0")/../.."

batch=256 hidden=256,256 reps=5 updates="" two=1 jobs=1 json=0 tune_malloc=1 torch=1
obs=9 discrete=3 params=1,1,1
hsac=build/bin/hsac build_dir=build-libtorch py=/usr/bin/python3

usage() {
    sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'
    cat <<'EOF'

  --batch N                minibatch rows (default 256)
  --hidden W,W             hidden widths of actor and critics (default 256,256; e.g. 128 for 1×128)
  --reps N                 timed repetitions per implementation, median reported (default 5)
  --updates N              updates per repetition of the torch baselines (default: about 0.5 s each)
  --skip-two-threads       only the one-thread configuration
  --skip-torch             no PyTorch / libtorch runs (with RLTOOLS_DIR: only the RLtools comparison)
  --jobs N                 parallel jobs when building the libtorch baseline (default 1)
  --glibc-malloc-defaults  do not set MALLOC_MMAP_THRESHOLD_ / MALLOC_TRIM_THRESHOLD_
  --json                   print one JSON object as the last line
EOF
}

die() {
    echo "compare_update.sh: $*" >&2
    exit 1
}

while [ $# -gt 0 ]; do
    case "$1" in
        --batch) batch="${2:?--batch needs a value}"; shift 2 ;;
        --hidden) hidden="${2:?--hidden needs a value}"; shift 2 ;;
        --reps) reps="${2:?--reps needs a value}"; shift 2 ;;
        --updates) updates="${2:?--updates needs a value}"; shift 2 ;;
        --jobs|-j) jobs="${2:?--jobs needs a value}"; shift 2 ;;
        --skip-two-threads) two=0; shift ;;
        --skip-torch) torch=0; shift ;;
        --glibc-malloc-defaults) tune_malloc=0; shift ;;
        --json) json=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown option $1" ;;
    esac
done
for v in "$batch" "$reps" "$jobs" ${updates:+"$updates"}; do
    [[ "$v" =~ ^[1-9][0-9]*$ ]] || die "expected a positive integer, got '$v'"
done
[[ "$hidden" =~ ^[1-9][0-9]*(,[1-9][0-9]*)*$ ]] || die "--hidden wants widths like 256,256, got '$hidden'"

# --- prerequisites -----------------------------------------------------------------------------
[ -x "$hsac" ] || die "$hsac is missing: build the release configuration first
    cmake --preset release && cmake --build --preset release"
[ -x "$py" ] || die "$py is missing:  sudo apt-get install python3 python3-torch"
if [ -n "${RLTOOLS_DIR:-}" ]; then
    [ -d "$RLTOOLS_DIR/include/rl_tools" ] \
        || die "RLTOOLS_DIR=$RLTOOLS_DIR does not look like an RLtools source tree (no include/rl_tools)"
fi
[ "$torch" = 1 ] || [ -n "${RLTOOLS_DIR:-}" ] || die "--skip-torch without RLTOOLS_DIR leaves nothing to run"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
malloc_env=()
[ "$tune_malloc" = 1 ] && malloc_env=(MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=268435456)
shape=(--obs "$obs" --discrete "$discrete" --hidden "$hidden" --batch "$batch")

# run NAME OPENBLAS_THREADS CMD...: the last stdout line (JSON) into $tmp/NAME.json, or the error
# into $tmp/NAME.err; the human-readable lines go to stderr as progress
run() {
    local name=$1 blas=$2
    shift 2
    echo "== $name (OPENBLAS_NUM_THREADS=$blas): $*" >&2
    if env -u OMP_NUM_THREADS -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "${malloc_env[@]}" OPENBLAS_NUM_THREADS="$blas" \
        "$@" >"$tmp/$name.out" 2>"$tmp/$name.stderr"; then
        sed '$d' "$tmp/$name.out" >&2
        tail -n 1 "$tmp/$name.out" >"$tmp/$name.json"
    else
        cat "$tmp/$name.out" "$tmp/$name.stderr" >&2
        tail -n 1 "$tmp/$name.stderr" >"$tmp/$name.err"
    fi
}

if [ "$torch" = 1 ]; then
"$py" -c 'import torch' 2>/dev/null || die "PyTorch is not importable by $py:
    sudo apt-get install python3-torch"
command -v cmake >/dev/null || die "cmake is missing:  sudo apt-get install cmake"
torch_cmake=""
for f in /usr/lib/*/cmake/Torch/TorchConfig.cmake /usr/lib/cmake/Torch/TorchConfig.cmake; do
    [ -f "$f" ] && torch_cmake=$f && break
done
[ -n "$torch_cmake" ] || [ -f "$build_dir/CMakeCache.txt" ] || die "libtorch's CMake config (TorchConfig.cmake) is missing:
    sudo apt-get install libtorch-dev"

# --- the libtorch baseline (incremental: a no-op once built) -------------------------------------
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
    cmake -S perf/baselines/libtorch -B "$build_dir" -DCMAKE_BUILD_TYPE=Release >&2 \
        || die "configuring perf/baselines/libtorch failed (is libtorch-dev installed?)"
fi
cmake --build "$build_dir" -j "$jobs" >&2 || die "building the libtorch baseline failed"
libtorch="$build_dir/torch_update"

# --- runs --------------------------------------------------------------------------------------
if [ -z "$updates" ]; then
    # about 0.5 s per repetition: 40 updates for 2×256 at batch 256, scaled by the flop count,
    # within [10, 400] (small nets are overhead-bound, so they do not scale down with the flops)
    updates=$("$py" -c "
h=[int(w) for w in '$hidden'.split(',')]; c=$obs+$discrete
io=c*h[0]+sum(a*b for a,b in zip(h,h[1:]))+h[-1]*$discrete
print(max(10, min(400, round(40*256*(12*256+256*256+256*3)/($batch*io)))))")
fi

hsac_run() { run "$1" "$2" "$hsac" bench update --single-pass "${shape[@]}" --params "$params" --reps "$reps" --threads "$3" --json; }
py_run() { run "$1" "$2" "$py" perf/baselines/torch_update.py "${shape[@]}" --reps "$reps" --updates "$updates" --threads "$3" --json; }
lt_run() { run "$1" "$2" "$libtorch" "${shape[@]}" --reps "$reps" --updates "$updates" --threads "$3" --json; }

echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
hsac_run hsac_t1 1 1
py_run pytorch_t1 1 1
lt_run libtorch_t1 1 1
if [ "$two" = 1 ]; then
    hsac_run hsac_t2 1 2
    py_run pytorch_t1_blas2 2 1
    py_run pytorch_t2_blas1 1 2
    lt_run libtorch_t1_blas2 2 1
    lt_run libtorch_t2_blas1 1 2
fi
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
echo "load average after: $load_after" >&2

# --- table -------------------------------------------------------------------------------------
"$py" - "$tmp" "$batch" "$hidden" "$reps" "$updates" "$two" "$tune_malloc" "$load_after" <<'EOF'
import json, os, sys, torch
tmp, batch, hidden, reps, updates, two, tuned, load = sys.argv[1:]
def get(name):
    p = os.path.join(tmp, name)
    if os.path.exists(p + ".json"):
        d = json.load(open(p + ".json"))
        lo, hi = d.get("updates_per_s_range", d.get("range"))
        return {"updates_per_s": d["updates_per_s"], "min": lo, "max": hi,
                **({"openblas_core": d["openblas_core"]} if "openblas_core" in d else {})}
    err = open(p + ".err").read().strip() if os.path.exists(p + ".err") else "did not run"
    return {"error": err}
def best(a, b):
    # the faster of the two two-core torch settings (by median)
    ra, rb = get(a), get(b)
    for r, n in ((ra, a), (rb, b)):
        r["setting"] = "torch threads 1, OPENBLAS 2" if "blas2" in n else "torch threads 2, OPENBLAS 1"
    ok = [r for r in (ra, rb) if "updates_per_s" in r]
    return (max(ok, key=lambda r: r["updates_per_s"]) if ok else ra), [ra, rb]
def cell(r):
    if "updates_per_s" not in r:
        return "— (" + r["error"].split(": ")[-1].replace("|", "/")[:60] + ")"
    f = "%.0f" if r["updates_per_s"] >= 100 else "%.1f"
    return (f + " [" + f + ", " + f + "]") % (r["updates_per_s"], r["min"], r["max"])
def ratio(a, b):
    return a["updates_per_s"] / b["updates_per_s"] if "updates_per_s" in a and "updates_per_s" in b else None
configs = [("1 thread", get("hsac_t1"), get("pytorch_t1"), get("libtorch_t1"), None, None)]
if two == "1":
    p, pall = best("pytorch_t1_blas2", "pytorch_t2_blas1")
    l, lall = best("libtorch_t1_blas2", "libtorch_t2_blas1")
    configs.append(("2 cores (hsac --threads 2)", get("hsac_t2"), p, l, pall, lall))
print()
print(f"Obs 9, K = 3, params 1,1,1, hidden {hidden}, batch {batch}, single-pass critic; median of {reps} "
      f"[min, max] updates/s; torch {torch.__version__}, {updates} updates per torch repetition; "
      f"malloc {'tuned' if tuned == '1' else 'glibc defaults'}; load average after {load}")
print()
print("| configuration | hsac | PyTorch | libtorch | hsac/PyTorch | hsac/libtorch |")
print("|---|---|---|---|---|---|")
out = []
for name, h, p, l, pall, lall in configs:
    rp, rl = ratio(h, p), ratio(h, l)
    fmt = lambda x: "—" if x is None else f"{x:.2f}×"
    print(f"| {name} | {cell(h)} | {cell(p)} | {cell(l)} | {fmt(rp)} | {fmt(rl)} |")
    row = {"configuration": name, "hsac": h, "pytorch": p, "libtorch": l,
           "hsac_over_pytorch": rp, "hsac_over_libtorch": rl}
    if pall:
        row["pytorch_settings"], row["libtorch_settings"] = pall, lall
    out.append(row)
for name, h, p, l, pall, lall in configs:
    if pall:
        print()
        for impl, rows in (("PyTorch", pall), ("libtorch", lall)):
            print(f"{name}, {impl}: " + "; ".join(f"{r['setting']}: {cell(r)}" for r in rows)
                  + f" — the table shows the faster ({max(rows, key=lambda r: r.get('updates_per_s', 0))['setting']})")
cores = sorted({get(n).get("openblas_core", "?") for n in ("pytorch_t1", "libtorch_t1")})
print()
print("OpenBLAS core in the baselines (OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE removed): " + ", ".join(cores))
json.dump({"batch": int(batch), "hidden": hidden, "reps": int(reps), "torch_updates": int(updates),
           "malloc_tuned": tuned == "1", "load_after": load, "openblas_cores": cores, "configs": out},
          open(os.path.join(tmp, "torch_table.json"), "w"))
EOF
fi

# --- RLtools: the continuous SAC update and the Pendulum example -------------------------------
if [ -n "${RLTOOLS_DIR:-}" ]; then
    IFS=, read -r -a widths <<<"$hidden"
    for w in "${widths[@]}"; do
        [ "$w" = "${widths[0]}" ] || die "RLtools' networks have one width: --hidden $hidden has several"
    done
    rlt=perf/baselines/rltools/build_and_run.sh
    cshape=(--obs "$obs" --discrete 0 --params 3 --hidden "$hidden" --batch "$batch" --reps "$reps" --threads 1 --json)
    echo "load average before the RLtools runs: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
    # the RLtools binary first (its first use compiles it), then hsac around it
    run rltools_update 1 "$rlt" "$RLTOOLS_DIR" build-rltools update "$obs" 3 "${widths[0]}" "${#widths[@]}" \
        "$batch" --reps "$reps"
    run hsac_cont_fp32 1 "$hsac" bench update "${cshape[@]}" --precision fp32
    run hsac_cont_bf16 1 "$hsac" bench update "${cshape[@]}" --precision bf16
    run rltools_update_again 1 "$rlt" "$RLTOOLS_DIR" build-rltools update "$obs" 3 "${widths[0]}" \
        "${#widths[@]}" "$batch" --reps "$reps"
    # Pendulum: hsac's preset, seeds 0-9, wall seconds of each whole run (its directory in $tmp)
    for s in 0 1 2 3 4 5 6 7 8 9; do
        t0=$(date +%s.%N)
        env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$hsac" train --env pendulum --preset rltools --seed "$s" \
            --out "$tmp/pendulum-$s" --quiet --json | tail -n 1 >"$tmp/pendulum-$s.json" \
            || die "hsac train --env pendulum --preset rltools --seed $s failed"
        t1=$(date +%s.%N)
        echo "$s $t0 $t1" >>"$tmp/pendulum.times"
    done
    run rltools_pendulum 1 "$rlt" "$RLTOOLS_DIR" build-rltools pendulum --seeds 0-9
    echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
    "$py" - "$tmp" "$hidden" "$batch" "$reps" <<'EOF'
import json, os, statistics, sys
tmp, hidden, batch, reps = sys.argv[1:]
def get(name):
    p = os.path.join(tmp, name)
    if os.path.exists(p + ".json"):
        return json.load(open(p + ".json"))
    return {"error": open(p + ".err").read().strip() if os.path.exists(p + ".err") else "did not run"}
def cell(d):
    if "updates_per_s" not in d:
        return "— (" + d["error"][-60:].replace("|", "/") + ")"
    lo, hi = d.get("updates_per_s_range", d.get("range"))
    return "%.0f [%.0f, %.0f]" % (d["updates_per_s"], lo, hi)
def ratio(a, b):
    return a["updates_per_s"] / b["updates_per_s"] if "updates_per_s" in a and "updates_per_s" in b else None
fmt = lambda x: "—" if x is None else f"{x:.2f}×"
r, h32, h16, r2 = (get(n) for n in ("rltools_update", "hsac_cont_fp32", "hsac_cont_bf16", "rltools_update_again"))
# the faster of RLtools' two runs is the one the ratios divide by
rb = max((d for d in (r, r2) if "updates_per_s" in d), key=lambda d: d["updates_per_s"], default=r)
print()
print(f"Continuous SAC update, obs 9, 3 actions, hidden {hidden}, batch {batch}, one thread; median of {reps} "
      f"[min, max] updates/s; RLtools backend {rb.get('backend', '?')}, OpenBLAS core {rb.get('openblas_core', '?')}")
print()
print("| RLtools | hsac fp32 | hsac bf16 | RLtools (again) | fp32/RLtools | bf16/RLtools | bf16/fp32 |")
print("|---|---|---|---|---|---|---|")
print(f"| {cell(r)} | {cell(h32)} | {cell(h16)} | {cell(r2)} | {fmt(ratio(h32, rb))} | {fmt(ratio(h16, rb))} | "
      f"{fmt(ratio(h16, h32))} |")
print("(ratios against the faster of the two RLtools runs)")
walls, rets = [], []
for line in open(os.path.join(tmp, "pendulum.times")):
    s, t0, t1 = line.split()
    walls.append(float(t1) - float(t0))
    rets.append(json.load(open(os.path.join(tmp, f"pendulum-{s}.json")))["eval_return_mean"])
rp = get("rltools_pendulum")
pend = {"hsac_wall_s_median": statistics.median(walls), "hsac_wall_s_range": [min(walls), max(walls)],
        "hsac_return_median": statistics.median(rets), "hsac_returns": rets, "rltools": rp}
print()
print("| Pendulum SAC, 10 runs | wall s, median [min, max] | final return, median |")
print("|---|---|---|")
print(f"| hsac train --env pendulum --preset rltools, one core (seeds 0-9) | {pend['hsac_wall_s_median']:.2f} "
      f"[{min(walls):.2f}, {max(walls):.2f}] | {pend['hsac_return_median']:.1f} |")
if "wall_s_median" in rp:
    lo, hi = rp["wall_s_range"]
    rr = rp.get("returns")
    print(f"| RLtools example ({rp.get('source', '?')}) | {rp['wall_s_median']:.2f} [{lo:.2f}, {hi:.2f}] | "
          f"{'%.1f' % statistics.median(rr) if rr else '—'} |")
    pend["rltools_over_hsac"] = rp["wall_s_median"] / pend["hsac_wall_s_median"]
    x = pend["rltools_over_hsac"]
    print(f"\nhsac is {x:.2f}× faster than RLtools' example (median wall times)" if x >= 1 else
          f"\nhsac is {1 / x:.2f}× slower than RLtools' example (median wall times)")
    print("(both on one core; RLtools' wall includes its evaluations every 1000 steps, hsac's its final one)")
else:
    print(f"| RLtools example | — ({rp.get('error', '')[-60:]}) | |")
json.dump({"update": {"rltools": r, "hsac_fp32": h32, "hsac_bf16": h16, "rltools_again": r2,
                      "fp32_over_rltools": ratio(h32, rb), "bf16_over_rltools": ratio(h16, rb)},
           "pendulum": pend}, open(os.path.join(tmp, "rltools_table.json"), "w"))
EOF
fi

if [ "$json" = 1 ]; then
    "$py" - "$tmp" <<'EOF'
import json, os, sys
tmp = sys.argv[1]
out = {}
for name, key in (("torch_table.json", None), ("rltools_table.json", "rltools")):
    p = os.path.join(tmp, name)
    if os.path.exists(p):
        d = json.load(open(p))
        if key:
            out[key] = d
        else:
            out.update(d)
print(json.dumps(out))
EOF
fi

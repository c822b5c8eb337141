# paired by seed: a sweep (NEW) against the same seeds of another (REF): the selected policy's and the
# final weights' test paths and track, and every validation row both runs have (select.csv, 100 paths)
# usage: compare.py REF_SWEEP_DIR NEW_SWEEP_DIR
import csv, json, sys

ref, new = sys.argv[1], sys.argv[2]


def pct(x):
    return f"{100 * x:.0f} %"


def trk(s):
    return "finished" if s["test_track_finished"] else "not"


def val(d, s):
    return {r["env_steps"]: float(r["completion_rate"]) for r in csv.DictReader(open(f"{d}/seed-{s}/select.csv"))}


def sd(v):
    m = sum(v) / len(v)
    return (sum((x - m) ** 2 for x in v) / (len(v) - 1)) ** 0.5


print("| seed | test paths, selected (final): new / ref | track, selected (final): new / ref "
      "| validation over the same rows: mean, min, sd, max, new / ref |")
print("|---|---|---|---|")
rows = []
for s in range(5):
    try:
        a, b = (json.load(open(f"{d}/seed-{s}/summary.json")) for d in (ref, new))
    except FileNotFoundError:
        continue
    va, vb = val(ref, s), val(new, s)
    ks = [k for k in vb if k in va]
    A, B = [va[k] for k in ks], [vb[k] for k in ks]
    rows.append((a, b, A, B))
    print(f"| {s} | {pct(b['suite']['completion_rate'])} ({pct(b['suite_final']['completion_rate'])}) / "
          f"{pct(a['suite']['completion_rate'])} ({pct(a['suite_final']['completion_rate'])}) | "
          f"{trk(b['suite'])} ({trk(b['suite_final'])}) / {trk(a['suite'])} ({trk(a['suite_final'])}) | "
          f"{100 * sum(B) / len(B):.1f}, {100 * min(B):.0f}, {100 * sd(B):.1f}, {100 * max(B):.0f} / "
          f"{100 * sum(A) / len(A):.1f}, {100 * min(A):.0f}, {100 * sd(A):.1f}, {100 * max(A):.0f} ({len(ks)} rows) |")
n = len(rows)
m = lambda f: sum(f(r) for r in rows) / n
print(f"\n{n} seeds: selected {100 * m(lambda r: r[1]['suite']['completion_rate']):.1f} % against "
      f"{100 * m(lambda r: r[0]['suite']['completion_rate']):.1f} %; final weights "
      f"{100 * m(lambda r: r[1]['suite_final']['completion_rate']):.1f} % against "
      f"{100 * m(lambda r: r[0]['suite_final']['completion_rate']):.1f} %; track, selected "
      f"{sum(r[1]['suite']['test_track_finished'] for r in rows):.0f} against "
      f"{sum(r[0]['suite']['test_track_finished'] for r in rows):.0f}, final "
      f"{sum(r[1]['suite_final']['test_track_finished'] for r in rows):.0f} against "
      f"{sum(r[0]['suite_final']['test_track_finished'] for r in rows):.0f}; validation mean "
      f"{100 * m(lambda r: sum(r[3]) / len(r[3])):.1f} % against {100 * m(lambda r: sum(r[2]) / len(r[2])):.1f} %")

#!/usr/bin/python3
# summ.py: one line of a drive eval --json (stdin): completion, failures by outcome, early failures
import json, sys
j = json.loads(sys.stdin.read().strip().splitlines()[-1])
it = j["items"]
fails = [x for x in it if not x["finished"]]
early = [x["path"] for x in fails if x["steps"] < 400]
out = {}
for x in fails: out[int(x["outcome"])] = out.get(int(x["outcome"]), 0) + 1
print(f"{sys.argv[1] if len(sys.argv)>1 else ''} done {j['completion_rate']:.3f} time {j['mean_completion_time_s']:.1f} "
      f"shb {j['straight_hand_brake_rate']:.3f} hp {j['hairpin_hand_brake_rate']:.2f} outcomes {out} early(<400 steps) {early}")

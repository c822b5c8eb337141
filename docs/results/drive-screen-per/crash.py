#!/usr/bin/python3
# crash.py TRACE.json: for each path not finished, where it ended: the smallest road radius within
# 40 m of the end, the speed 1 s and 0.1 s before, whether the hand brake was on in the last second
import json, math, sys
j = json.load(open(sys.argv[1]))
for it in j["items"]:
    row = it["row"]
    if row["finished"]: continue
    cx, cy = it["course"]["x"], it["course"]["y"]
    x, y, v, f = it["x"], it["y"], it["value"], it["flag"]
    ex, ey = x[-1], y[-1]
    k = min(range(len(cx)), key=lambda i: (cx[i]-ex)**2 + (cy[i]-ey)**2)
    def radius(i):
        if i < 3 or i + 3 >= len(cx): return 1e9
        ax, ay, bx, by, qx, qy = cx[i-3], cy[i-3], cx[i], cy[i], cx[i+3], cy[i+3]
        d = 2 * (ax*(by-qy) + bx*(qy-ay) + qx*(ay-by))
        if abs(d) < 1e-9: return 1e9
        a2, b2, q2 = ax*ax+ay*ay, bx*bx+by*by, qx*qx+qy*qy
        ux = (a2*(by-qy) + b2*(qy-ay) + q2*(ay-by)) / d; uy = (a2*(qx-bx) + b2*(ax-qx) + q2*(bx-ax)) / d
        return math.hypot(ax-ux, ay-uy)
    rmin = min(radius(i) for i in range(max(0, k-20), min(len(cx), k+20)))
    n = len(v)
    print(f"{it['name']:>4} {row['outcome_name']:9} step {n:5d} Rmin {rmin:6.1f} m  v(-1s) {v[max(0,n-21)]:5.1f} v(end) {v[-1]:5.1f} hb(last 1 s) {sum(f[-20:]):2d}")

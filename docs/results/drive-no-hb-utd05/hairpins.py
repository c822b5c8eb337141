#!/usr/bin/python3
"""How a policy takes the hairpins of a traced suite (hsac eval --paths test --trace T).

For every run of course samples whose curvature passes 1/6.5 m (radius under 6.5 m: the hairpins, R 4-6 m) it prints
whether the car got 15 m past it (passed) or not (failed), the steps it spent within 15 m of it, its
slowest and entry speed there, and the range of its lateral offset (left positive). usage: hairpins.py TRACE.json
"""
import json
import math
import sys


def main(path):
    d = json.load(open(path))
    for it in d["items"]:
        cx, cy = it["course"]["x"], it["course"]["y"]
        n = len(cx)
        S = [0.0]
        for i in range(1, n):
            S.append(S[-1] + math.hypot(cx[i] - cx[i - 1], cy[i] - cy[i - 1]))
        H = [math.atan2(cy[i + 1] - cy[i], cx[i + 1] - cx[i]) for i in range(n - 1)]
        K = [0.0] * n
        for i in range(1, n - 1):
            dh = (H[i] - H[i - 1] + math.pi) % (2 * math.pi) - math.pi
            K[i] = dh / max(1e-9, S[i + 1] - S[i])
        runs, i = [], 0
        while i < n:
            if abs(K[i]) > 1 / 6.5:
                j = i
                while j < n and abs(K[j]) > 1 / 8:
                    j += 1
                runs.append((S[i], S[j - 1]))
                i = j + 5
            else:
                i += 1
        # the driven line projected on the course, in a window that follows the car
        X, Y, V = it["x"], it["y"], it["value"]
        idx, prog = 0, []
        for k in range(len(X)):
            best = None
            for j in range(max(0, idx - 5), min(n - 1, idx + 15)):
                ax, ay = cx[j], cy[j]
                bx, by = cx[j + 1] - ax, cy[j + 1] - ay
                L2 = bx * bx + by * by
                t = max(0.0, min(1.0, ((X[k] - ax) * bx + (Y[k] - ay) * by) / L2))
                px, py = ax + t * bx, ay + t * by
                dd = (X[k] - px) ** 2 + (Y[k] - py) ** 2
                if best is None or dd < best[0]:
                    h = math.atan2(by, bx)
                    ey = -math.sin(h) * (X[k] - px) + math.cos(h) * (Y[k] - py)
                    best = (dd, j, S[j] + t * math.sqrt(L2), ey)
            idx = best[1]
            prog.append((best[2], best[3], V[k]))
        for a, b in runs:
            near = [p for p in prog if a - 15 <= p[0] <= b + 15]
            kk = [K[i] for i in range(n) if a <= S[i] <= b]
            turn = "L" if sum(kk) > 0 else "R"
            head = "%-10s hairpin %4.0f-%4.0f m  R %.1f m %s" % (it["name"], a, b, 1 / max(map(abs, kk)), turn)
            if not near:
                print(head + ": not reached")
                continue
            vs, eys = [p[2] for p in near], [p[1] for p in near]
            head += ": passed" if max(p[0] for p in prog) > b + 15 else ": failed"
            print(head + " %3d steps, speed min %4.1f entry %4.1f m/s, lateral %+.2f .. %+.2f m"
                  % (len(near), min(vs), vs[0], min(eys), max(eys)))


if __name__ == "__main__":
    main(sys.argv[1])

# every miss of a suite trace (hsac eval --policy P --paths test --trace T.json): how it ended, the
# smallest centre-line radius within 40 m before and 10 m past where it ended (three-point circles of
# the 2 m course points), the grip speed there sqrt(mu g R) with mu = 1 (specs/drive.md §5.1), the
# speed 2 s before the end and the highest in the last 4 s, and the hand-brake steps of the last 2 s
# (of 40); usage: misses.py T.json LABEL
import json, math, sys


def radius(cx, cy, i):
    ax, ay, bx, by, qx, qy = cx[i - 1], cy[i - 1], cx[i], cy[i], cx[i + 1], cy[i + 1]
    cross = abs((bx - ax) * (qy - ay) - (by - ay) * (qx - ax))
    if cross < 1e-9:
        return math.inf
    return math.hypot(bx - ax, by - ay) * math.hypot(qx - bx, qy - by) * math.hypot(qx - ax, qy - ay) / (2 * cross)


d = json.load(open(sys.argv[1]))
for it in d['items']:
    how = it['row']['outcome_name']
    if how == 'finished':
        continue
    cx, cy = it['course']['x'], it['course']['y']
    x, y, v, f = it['x'], it['y'], it['value'], it['flag']
    n = len(x)
    end = min(range(len(cx)), key=lambda j: (cx[j] - x[-1]) ** 2 + (cy[j] - y[-1]) ** 2)
    ds = math.hypot(cx[1] - cx[0], cy[1] - cy[0])
    lo, hi = max(1, end - int(40 / ds)), min(len(cx) - 2, end + int(10 / ds))
    r = min((radius(cx, cy, j) for j in range(lo, hi + 1)), default=math.inf)
    print('%s %-11s %-9s steps %5d  R_min %6.1f m  grip %5.1f m/s  speed -2 s %5.1f  max last 4 s %5.1f  '
          'hand brake last 2 s %2d' % (sys.argv[2], it['name'], how, n, r, math.sqrt(9.81 * r), v[max(0, n - 40)],
                                       max(v[max(0, n - 80):]), sum(f[max(0, n - 40):])))

#!/usr/bin/python3
# how close to the road's edge a traced policy drives (hsac eval --policy P --paths test --trace T.json):
# per step the distance of the car's centre from the centre line (the course polyline of the trace,
# searched in a window that follows the car, like the env's projection), then over all paths of a trace
# the share of steps beyond 2.5 m and 3.0 m (the road's edge is 3.5 m), how many paths go beyond 3.0 m
# and the median of the paths' largest distance; usage: edge.py T.json [T.json ...]
# (imported, project() gives each step's arc length along the course and distance from it)
import json, math, sys


def project(item):
    """per step (arc length of the course point nearest the car, distance from the course)"""
    cx, cy = item['course']['x'], item['course']['y']
    arc = [0.0]
    for j in range(1, len(cx)):
        arc.append(arc[-1] + math.hypot(cx[j] - cx[j - 1], cy[j] - cy[j - 1]))
    idx, out = 0, []
    for px, py in zip(item['x'], item['y']):
        lo, hi = max(0, idx - 10), min(len(cx) - 1, idx + 25)
        idx = min(range(lo, hi), key=lambda j: (cx[j] - px) ** 2 + (cy[j] - py) ** 2)
        best = math.inf
        for a in (idx - 1, idx):
            if a < 0 or a + 1 >= len(cx):
                continue
            ax, ay, bx, by = cx[a], cy[a], cx[a + 1], cy[a + 1]
            t = ((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / ((bx - ax) ** 2 + (by - ay) ** 2)
            t = min(1.0, max(0.0, t))
            best = min(best, math.hypot(px - ax - t * (bx - ax), py - ay - t * (by - ay)))
        out.append((arc[idx], best))
    return out


def distances(item):
    return [d for _, d in project(item)]


def main(files):
    for f in files:
        items = json.load(open(f))['items']
        steps = over25 = over30 = 0
        peaks = []
        for it in items:
            d = distances(it)
            steps += len(d)
            over25 += sum(x > 2.5 for x in d)
            over30 += sum(x > 3.0 for x in d)
            peaks.append(max(d))
        peaks.sort()
        n = len(peaks)
        med = peaks[n // 2] if n % 2 else (peaks[n // 2 - 1] + peaks[n // 2]) / 2
        print('%s  steps %6d  beyond 2.5 m %5.2f %%  beyond 3.0 m %5.2f %%  paths beyond 3.0 m %2d of %d  '
              'median largest %.2f m' % (f, steps, 100 * over25 / steps, 100 * over30 / steps,
                                         sum(p > 3.0 for p in peaks), n, med))


if __name__ == '__main__':
    main(sys.argv[1:])

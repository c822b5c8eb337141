#!/usr/bin/python3
# where and how drive policies lose the test track: for every policy a sweep's model selection kept
# (SWEEP/seed-N/selected/STEPS.bin, each a best validation score when it was written) the test track
# driven (hsac eval --paths track --trace), how it ended, after how many steps and where (arc length
# of the course point nearest the car's last position), the speed (from the traced
# positions, 20 Hz) where the car reaches 340, 362 (the R 20 m corner's start), 380 and 395 m of the
# track (its chicane's first arc starts at about 394 m), and the largest distance from the centre
# line from 340 to 430 m; with --validation also each policy's largest distance from the centre line
# on its validation paths (config.json's select_first, select_paths): median, mean and largest over
# paths, and how many go beyond 3.0 m. "tie" marks the policies at their seed's best validation score.
# usage: track_loss.py [--validation] [--hsac PATH] SWEEP [SWEEP ...]
import csv, json, math, os, subprocess, sys, tempfile
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'drive-train-margin'))
from edge import project  # noqa: E402

args = sys.argv[1:]
validation = '--validation' in args
args = [a for a in args if a != '--validation']
hsac = '/work/main/build/bin/hsac'
if '--hsac' in args:
    i = args.index('--hsac')
    hsac = args[i + 1]
    del args[i:i + 2]
tmp = tempfile.mkdtemp()
trace = os.path.join(tmp, 't.json')


def traced(policy, paths):
    subprocess.run([hsac, 'eval', '--policy', policy, '--paths', paths, '--trace', trace], check=True,
                   capture_output=True)
    return json.load(open(trace))['items']


for sweep in args:
    for seed in sorted(d for d in os.listdir(sweep) if d.startswith('seed-')):
        d = os.path.join(sweep, seed)
        if not os.path.exists(os.path.join(d, 'select.csv')):
            continue
        comp = {int(r['env_steps']): float(r['completion_rate']) for r in csv.DictReader(open(d + '/select.csv'))}
        top = max(comp.values())
        cfg = json.load(open(d + '/config.json'))
        for f in sorted(os.listdir(d + '/selected'), key=lambda n: int(n.split('.')[0])):
            steps = int(f.split('.')[0])
            p = os.path.join(d, 'selected', f)
            it = traced(p, 'track')[0]
            pr = project(it)
            x, y = it['x'], it['y']
            v = [0.0] + [20 * math.hypot(x[i] - x[i - 1], y[i] - y[i - 1]) for i in range(1, len(x))]
            at = lambda s0: next(('%5.1f' % v[i] for i, (s, _) in enumerate(pr) if s >= s0), '    -')
            near = [e for s, e in pr if 340 <= s <= 430]
            row = '%s %s %8d val %.2f%s  track %-9s steps %4d at %6.1f m  v at 340/362/380/395 m %s %s %s %s  largest e_y %s' % (
                os.path.basename(os.path.dirname(os.path.abspath(sweep)) if os.path.basename(sweep) == 'sw' else sweep),
                seed, steps, comp.get(steps, float('nan')), ' tie' if comp.get(steps) == top else '    ',
                it['row']['outcome_name'], len(x), pr[-1][0], at(340), at(362), at(380), at(395),
                '%.2f m' % max(near) if near else '    -')
            if validation:
                a = cfg['select_first']
                peaks = sorted(max(d for _, d in project(i)) for i in traced(p, '%d-%d' % (a, a + cfg['select_paths'] - 1)))
                n = len(peaks)
                row += '  validation largest e_y median %.2f mean %.2f max %.2f, beyond 3.0 m %d of %d' % (
                    peaks[n // 2], sum(peaks) / n, peaks[-1], sum(q > 3 for q in peaks), n)
            print(row, flush=True)

#!/usr/bin/python3
"""Projected env steps/s of `hsac train --distributed` for A actor machines (docs/DISTRIBUTED.md).

Per learner tick, with A actors of n envs each (N = A n envs), update-to-data ratio u, learner
update rate U, snapshot interval M, and sigma = min(1, N u / M) snapshots per tick:

  T_learn = N u / U                                 the tick's updates (beside the acting side)
  T_msg   = A (m + b_rows / B) + A (m + b_credit / B) + sigma A (m + b_snap / B)
                                                    the learner's messages, one NIC and one thread
  T_actor = n / s_a  (+ 2 L in lock-step, K = 0)    one actor's tick (pipelined when K >= 1)
  T       = max(T_learn, T_msg, T_actor) + tau0     tau0: the tick's serial overhead (commit, insert)
  X       = N / T env steps/s

The message sizes come from `hsac bench mpi --json` (measured, sized from the preset); U, tau0 and
s_a are measured here (see the doc); the network (B, L, m: bandwidth, one-way latency, per-message
CPU cost) is an assumption for 10 GbE unless `hsac bench mpi` was run across two machines.
Usage: dist_model.py BENCH_MPI.json --updates-per-s U --utd u [options]; prints a markdown table.
"""
import argparse
import json


def main():
    p = argparse.ArgumentParser()
    p.add_argument("bench", help="the last line of `hsac bench mpi --json`")
    p.add_argument("--updates-per-s", type=float, required=True)
    p.add_argument("--utd", type=float, required=True)
    p.add_argument("--envs-per-actor", type=int, default=8)
    p.add_argument("--actor-rate", type=float, required=True, help="env steps/s one actor machine makes")
    p.add_argument("--snapshot-every", type=float, default=4)
    p.add_argument("--snapshot-bytes", type=float, default=0, help="override (another policy size)")
    p.add_argument("--tick-overhead-us", type=float, default=20)
    p.add_argument("--bandwidth", type=float, default=1.17e9, help="bytes/s (10 GbE TCP payload)")
    p.add_argument("--latency-us", type=float, default=30)
    p.add_argument("--msg-cost-us", type=float, default=3, help="learner CPU per message (TCP)")
    p.add_argument("--lock-step", action="store_true")
    p.add_argument("--actors", default="8,16,32,64")
    a = p.parse_args()
    with open(a.bench) as f:
        b = json.loads(f.read().strip().splitlines()[-1])
    n, u, U, B = a.envs_per_actor, a.utd, a.updates_per_s, a.bandwidth
    head = 16  # the rows message's {tick, version}
    per_tr = (b["rows"]["bytes"] - head) / b["envs_per_actor"]
    rows = head + per_tr * n
    credit = b["credit"]["bytes"]
    snap = a.snapshot_bytes or b["snapshot"]["bytes"]
    m, L = a.msg_cost_us * 1e-6, a.latency_us * 1e-6
    print(f"| actors A | envs N | env steps/s | bound | learner link in / out | snapshots per tick |")
    print("|---|---|---|---|---|---|")
    for A in (int(x) for x in a.actors.split(",")):
        N = A * n
        sigma = min(1.0, N * u / a.snapshot_every)
        t_learn = N * u / U
        t_msg = A * (m + rows / B) + A * (m + credit / B) + sigma * A * (m + snap / B)
        t_actor = n / a.actor_rate + (2 * L if a.lock_step else 0)
        parts = {"learner": t_learn, "messages": t_msg, "actors": t_actor}
        bound = max(parts, key=parts.get)
        T = parts[bound] + a.tick_overhead_us * 1e-6
        X = N / T
        link_in = A * rows / T / B
        link_out = A * (credit + sigma * snap) / T / B
        print(f"| {A} | {N} | {X:,.0f} | {bound} | {100 * link_in:.2f} % / {100 * link_out:.2f} % | {sigma:.2f} |")
    print(f"\n(rows {per_tr:.0f} B per transition, snapshot {snap:.0f} B, credit {credit} B; "
          f"u {u}, U {U:,.0f} updates/s, n {n}, s_a {a.actor_rate:,.0f} env steps/s, M {a.snapshot_every:g}, "
          f"B {B / 1e9:.2f} GB/s, L {a.latency_us:g} us, m {a.msg_cost_us:g} us"
          f"{', lock-step' if a.lock_step else ''})")


if __name__ == "__main__":
    main()

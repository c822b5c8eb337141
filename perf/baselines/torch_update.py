#!/usr/bin/python3
"""The Hybrid SAC update of `hsac bench update --single-pass` in PyTorch, structured like CleanRL's
SAC: twin critics with targets, a tanh-squashed Gaussian per discrete action's parameters, the exact
discrete expectation and entropy, two temperatures learned in log space, Polyak averaging.

    apt-get install python3-torch   # Debian 12: PyTorch 1.13 (not needed by the build or the tests)
    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE OPENBLAS_NUM_THREADS=1 \
        /usr/bin/python3 perf/baselines/torch_update.py --threads 1 [--json]

Prints updates/s (median of --reps repetitions with the range) for the same shapes as our bench:
obs 9, K = 3, parameters 1,1,1, 2×256 networks, batch 256.
"""
import argparse
import json
import math
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


def openblas_core():
    """The kernel family OpenBLAS picked in this process (openblas_get_corename), or why unknown."""
    import ctypes
    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "openblas" in line.split()[-1].lower()}
        for path in sorted(libs):
            lib = ctypes.CDLL(path)
            if hasattr(lib, "openblas_get_corename"):
                lib.openblas_get_corename.restype = ctypes.c_char_p
                return lib.openblas_get_corename().decode()
        return "no OpenBLAS loaded"
    except OSError as e:
        return f"unknown ({e})"


def mlp(i, hidden, o):
    layers, d = [], i
    for h in hidden:
        layers += [nn.Linear(d, h), nn.ReLU()]
        d = h
    layers.append(nn.Linear(d, o))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    def __init__(self, obs, K, C, hidden, log_std_min=-5.0, log_std_max=2.0):
        super().__init__()
        self.K, self.C = K, C
        self.net = mlp(obs, hidden, K + 2 * C)
        self.lo, self.hi = log_std_min, log_std_max

    def forward(self, s):
        out = self.net(s)
        logits, mean, raw = out[:, :self.K], out[:, self.K:self.K + self.C], out[:, self.K + self.C:]
        rho = self.lo + 0.5 * (self.hi - self.lo) * (torch.tanh(raw) + 1)
        eps = torch.randn_like(mean)
        u = mean + rho.exp() * eps
        b = torch.tanh(u)
        # eps-form Gaussian plus the stable squash term, per parameter (one per discrete action)
        ell = -0.5 * eps ** 2 - 0.5 * math.log(2 * math.pi) - rho - 2 * (math.log(2) - u - F.softplus(-2 * u))
        logp = F.log_softmax(logits, dim=-1)
        return b, ell, logp, logp.exp()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--obs", type=int, default=9)
    ap.add_argument("--discrete", type=int, default=3)
    ap.add_argument("--hidden", default="256,256")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--updates", type=int, default=40, help="updates per repetition")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    hidden = [int(h) for h in a.hidden.split(",")]
    K, C, B = a.discrete, a.discrete, a.batch
    actor = Actor(a.obs, K, C, hidden)
    q1, q2 = mlp(a.obs + C, hidden, K), mlp(a.obs + C, hidden, K)
    q1t, q2t = mlp(a.obs + C, hidden, K), mlp(a.obs + C, hidden, K)
    q1t.load_state_dict(q1.state_dict())
    q2t.load_state_dict(q2.state_dict())
    log_ad = torch.zeros(1, requires_grad=True)
    log_ac = torch.zeros(1, requires_grad=True)
    opt_q = torch.optim.Adam(list(q1.parameters()) + list(q2.parameters()), lr=3e-4)
    opt_pi = torch.optim.Adam(actor.parameters(), lr=3e-4)
    opt_a = torch.optim.Adam([log_ad, log_ac], lr=3e-4)
    target_d, target_c, gamma, tau = 0.291, -1.0, 0.99, 0.005

    s, s2 = torch.rand(B, a.obs) * 2 - 1, torch.rand(B, a.obs) * 2 - 1
    ac = torch.rand(B, C) * 2 - 1
    ad = torch.arange(B) % K
    r, term = torch.rand(B) * 2 - 1, (torch.arange(B) % 17 == 0).float()

    def update():
        ad_, ac_ = log_ad.exp().detach(), log_ac.exp().detach()
        with torch.no_grad():
            b2, ell2, logp2, p2 = actor(s2)
            x2 = torch.cat([s2, b2], 1)
            qmin = torch.min(q1t(x2), q2t(x2))
            v = (p2 * (qmin - ac_ * ell2 - ad_ * logp2)).sum(1)
            y = r + gamma * (1 - term) * v
        x = torch.cat([s, ac], 1)
        qa1 = q1(x).gather(1, ad[:, None]).squeeze(1)
        qa2 = q2(x).gather(1, ad[:, None]).squeeze(1)
        lq = 0.5 * ((qa1 - y) ** 2).mean() + 0.5 * ((qa2 - y) ** 2).mean()
        opt_q.zero_grad()
        lq.backward()
        opt_q.step()
        b, ell, logp, p = actor(s)
        xs = torch.cat([s, b], 1)
        qhat = torch.min(q1(xs), q2(xs))
        # one joint objective: p weights the continuous terms (held constant there), exact discrete part
        j = (p * (ad_ * logp - qhat.detach())).sum(1) + (p.detach() * (ac_ * ell - qhat)).sum(1)
        opt_pi.zero_grad()
        j.mean().backward()
        opt_pi.step()
        hd = -(p.detach() * logp.detach()).sum(1).mean()
        hc = (p.detach() * (-ell.detach())).sum(1).mean()
        la = log_ad * (hd - target_d) + log_ac * (hc - target_c)
        opt_a.zero_grad()
        la.backward()
        opt_a.step()
        with torch.no_grad():
            for net, tgt in ((q1, q1t), (q2, q2t)):
                for pp, tp in zip(net.parameters(), tgt.parameters()):
                    tp.mul_(1 - tau).add_(pp, alpha=tau)

    for _ in range(5):
        update()
    rates = []
    for _ in range(a.reps):
        t0 = time.perf_counter()
        for _ in range(a.updates):
            update()
        rates.append(a.updates / (time.perf_counter() - t0))
    med = statistics.median(rates)
    core = openblas_core()
    print(f"pytorch {torch.__version__}: {med:.1f} updates/s [{min(rates):.1f}, {max(rates):.1f}] "
          f"(median of {a.reps}, threads {a.threads}, batch {B}, hidden {a.hidden}, OpenBLAS core {core})")
    if a.json:
        print(json.dumps({"updates_per_s": med, "range": [min(rates), max(rates)], "threads": a.threads,
                          "openblas_core": core}))


if __name__ == "__main__":
    main()

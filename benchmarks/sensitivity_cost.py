"""Cost of local sensitivity maps: forward-mode derivatives of every output w.r.t. 8 parameters at every
combination, relative to the forward sweep on the same combinations, and relative to central finite differences
(2 x 8 + 1 = 17 forward evaluations), all measured in the same run. CPU time is reported beside wall time
(both cores are used).

Usage: python benchmarks/sensitivity_cost.py [--n 65536] [--rounds 7] [--json]   Target (issue 30): <= 3x the forward
sweep, the median of interleaved per-round ratios (benchmarks/_timing.py).
``--json`` prints one JSON object (times, ratios, target, machine) as the last line.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")

import jax

jax.config.update("jax_enable_x64", True)
import numpy as np  # noqa: E402
from _machine import describe, machine  # noqa: E402
from _timing import interleaved, paired_ratio, summary  # noqa: E402

import pdm  # noqa: E402
from pdm.analysis import sensitivity as _sensitivity  # noqa: E402
from pdm.core.derivatives import plain_ad  # noqa: E402

WRT = [
    "platform.slope",
    "object.r_small",
    "object.r_big",
    "object.wheel_width",
    "object.axle_length",
    "object.density",
    "contact.mu_static",
    "contact.rolling_resistance",
]
OUT = ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin")  # the 8 of the first runs


def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def timed(fn, repeat=3):
    best_wall, best_cpu = np.inf, np.inf
    for _ in range(repeat):
        c0, t0 = cpu(), time.perf_counter()
        jax.block_until_ready(fn())
        best_wall, best_cpu = min(best_wall, time.perf_counter() - t0), min(best_cpu, cpu() - c0)
    return best_wall, best_cpu


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=65536)
    ap.add_argument("--chunk", type=int, default=8192)
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds of forward and AD")
    ap.add_argument("--plain-ad", action="store_true", help="also time plain AD (no derivative rules), same rounds")
    ap.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = ap.parse_args()
    base = pdm.load_config(os.path.join(os.path.dirname(__file__), "..", "configs", "paper_basic.yaml"))
    rng = np.random.default_rng(0)
    n = args.n
    vals = {
        "platform.slope": np.radians(rng.uniform(0.5, 5.0, n)),
        "object.r_small": rng.uniform(0.024, 0.034, n),
        "contact.rolling_resistance": rng.uniform(0.0, 0.003, n),
    }
    # every parameter in WRT is a batched leaf, so forward, AD and FD all use one in_axes (one compilation)
    vals = {**{w: np.full(n, float(pdm.get(base, w))) for w in WRT}, **vals}
    b, axes = pdm.batch(base, vals)
    fwd = lambda: pdm.evaluate(b, axes, "rolling", chunk_size=args.chunk)  # noqa: E731
    loc = lambda: _sensitivity.local_sensitivity(b, axes, "rolling", OUT, WRT, chunk_size=args.chunk)  # noqa: E731

    def fd():
        # central differences: 2 evaluations per parameter (+ the forward one)
        outs = [fwd()]
        for w in WRT:
            x = vals[w]
            h = 1e-6 * np.maximum(np.abs(x), 1e-3)
            for s in (+1, -1):
                q, _ = pdm.batch(base, {**vals, w: x + s * h})
                outs.append(pdm.evaluate(q, axes, "rolling", chunk_size=args.chunk))
        return outs

    # forward and AD interleaved round by round (benchmarks/_timing.py): the ratio is the median of per-round ratios
    # the same-run baseline: plain AD, without the rolling model's derivative rules (what it was before issue 30);
    # the engine keys its compiled Jacobian by the switch, so both stay compiled side by side
    def loc_plain():
        with plain_ad():
            return loc()

    fns = {"forward": fwd, "local_sensitivity": loc}
    if args.plain_ad:
        fns["local_sensitivity_plain_ad"] = loc_plain
    ts = interleaved(fns, args.rounds)
    rr = paired_ratio(ts["local_sensitivity"], ts["forward"])
    rp = paired_ratio(ts["local_sensitivity_plain_ad"], ts["forward"]) if args.plain_ad else None
    tf, tl = summary(ts["forward"])["median"], summary(ts["local_sensitivity"])["median"]
    _, cf = timed(fwd, repeat=1)
    _, cl = timed(loc, repeat=1)
    tfd, cfd = timed(fd, repeat=1)
    print(f"machine: {describe(machine())}; N = {n:,d}")
    print(f"forward sweep          : wall {tf:7.3f} s  cpu {cf:7.3f} s")
    print(f"local sensitivity (AD) : wall {tl:7.3f} s  cpu {cl:7.3f} s  -> {rr['median']:5.2f}x forward (target <= 3x;"
          f" per-round min {rr['min']:.2f}, max {rr['max']:.2f}, IQR {rr['q1']:.2f}-{rr['q3']:.2f}, {rr['n']} rounds)")  # fmt: skip
    if rp is not None:
        print(
            f"the same, plain AD     : -> {rp['median']:5.2f}x forward (per-round min {rp['min']:.2f}, max {rp['max']:.2f})"
        )
    print(f"central FD (17 evals)  : wall {tfd:7.3f} s  cpu {cfd:7.3f} s  -> {tfd / tf:5.2f}x forward")
    print(f"AD / FD                : {tl / tfd:5.2f}")
    if args.json:
        out = {
            "script": "sensitivity_cost",
            "machine": machine(),
            "n": n,
            "wall_s": {"forward": tf, "local_sensitivity": tl, "central_fd": tfd},
            "cpu_s": {"forward": cf, "local_sensitivity": cl, "central_fd": cfd},
            "ratio_ad_to_forward": rr["median"],
            "ratio_ad_to_forward_spread": rr,
            "ratio_plain_ad_to_forward_spread": rp,
            "rounds": args.rounds,
            "ratio_fd_to_forward": tfd / tf,
            "target_ratio_ad_to_forward_max": 3,
            "met": rr["median"] <= 3,
        }
        print(json.dumps(out))


if __name__ == "__main__":
    main()

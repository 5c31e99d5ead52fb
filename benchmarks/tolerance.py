"""Tolerance study targets (issue 19): Monte Carlo cost against one pdm.evaluate, delta method against Monte Carlo,
robust design yield, and the coverage of the yield's interval.

    python3 benchmarks/tolerance.py --json            # every measure (~5-8 min on a loaded 2-core machine)
    python3 benchmarks/tolerance.py --skip-robust     # without the robust design (the slowest part)

1. ``mc_vs_evaluate``: 2^20 (1,048,576) Monte Carlo samples of the rolling model -- sampling (scrambled Sobol',
   copula, ppf), the engine, every metric's statistics and the yield -- against one ``pdm.evaluate`` of the
   same number of rows (slope varied), same process, both compiled first. Goal <= 1.3x.
2. ``linearised_vs_mc``: the basic object with the tolerances of docs/tolerances.md (IT7 and IT9 radii, axle
   +/- 0.5 mm, slope +/- 0.1 deg): linearised std / Monte Carlo std of R_max, d_rel, t_quarter. Goal within 5 %.
3. ``robust``: configs/design_robust.yaml: the nominal and the robust design's yield on 131,072 fresh samples.
   Goal robust >= 0.95, nominal <= 0.6.
4. ``coverage``: the 95 % interval of the yield over 100 repeats of 10^5 samples (scrambled Sobol', seeds 1..100,
   and iid for comparison) against a 2^24 (16.8 million) sample reference. The metric is eq. (7)'s R (closed
   form, NumPy): the rolling model is too slow here for 10^9 evaluations; the interval's coverage is a property of
   the estimator, not of the model. Goal >= 95 of 100.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _machine import describe, machine  # noqa: E402

import pdm  # noqa: E402
from pdm.analysis import tolerance as A  # noqa: E402
from pdm.io.tolerance import load_robust, load_tolerance_spec  # noqa: E402
from pdm.sweep import tolerance as T  # noqa: E402

SPEC = ROOT / "sweeps" / "tolerance_basic.yaml"
IT9 = {"object.r_small": "+/- 0.026 mm", "object.r_big": "+/- 0.026 mm"}


def mc_once(tspec, n):
    """Sampling + engine + statistics + yield of n samples (what pdm-sim tolerance does per sample)."""
    dev = T.deviations(tspec, T.mc_scores(tspec, n))
    cols = {p: tspec.nominal[i] + dev[:, i] for i, p in enumerate(tspec.paths)}
    m = pdm.evaluate(*pdm.batch(tspec.sweep.base, cols), "rolling")
    ok = np.asarray(m.status) == 0
    stats = {}
    for o in ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin", "d_max_half_turn"):
        y = np.asarray(getattr(m, o))[ok]
        stats[o] = (y.mean(), y.std(), *np.percentile(y, [5, 50, 95]))
    for r in tspec.requirements:
        ok = ok & r.holds(getattr(m, r.metric))
    return A.yield_of(ok), stats


def bench_mc(n=1 << 20):
    tspec = load_tolerance_spec(SPEC)
    base = tspec.sweep.base
    slopes = np.radians(np.linspace(2.6, 2.8, n))
    b, ax = pdm.batch(base, {"platform.slope": slopes})
    pdm.evaluate(b, ax, "rolling")  # compile
    mc_once(tspec, 1 << 15)  # compile the 4-leaf batch
    t0 = time.perf_counter()
    pdm.evaluate(b, ax, "rolling")
    t_eval = time.perf_counter() - t0
    t0 = time.perf_counter()
    mc_once(tspec, n)
    t_mc = time.perf_counter() - t0
    return {
        "rows": n,
        "evaluate_s": round(t_eval, 3),
        "monte_carlo_s": round(t_mc, 3),
        "ratio": round(t_mc / t_eval, 3),
    }


def bench_linear():
    out = {}
    for name, flags in (("IT7", None), ("IT9", IT9)):
        tspec = load_tolerance_spec(SPEC, None, flags)
        _, _, var, _, outs = A.linearised(tspec, ("R_max", "d_rel", "t_quarter"), "rolling")
        dev = T.deviations(tspec, T.mc_scores(tspec))
        cols = {p: tspec.nominal[i] + dev[:, i] for i, p in enumerate(tspec.paths)}
        m = pdm.evaluate(*pdm.batch(tspec.sweep.base, cols), "rolling")
        out[name] = {
            o: {
                "std_mc": float(np.std(getattr(m, o), ddof=1)),
                "std_lin": float(np.sqrt(var[i])),
                "ratio": round(float(np.sqrt(var[i]) / np.std(getattr(m, o), ddof=1)), 4),
            }
            for i, o in enumerate(outs)
        }
    worst = max(abs(v["ratio"] - 1) for d in out.values() for v in d.values())
    return {**out, "worst_relative_difference": round(worst, 4)}


def bench_robust():
    from pdm.inverse.design import design
    from pdm.io.specs import load_design_spec
    from pdm.runner import run_robust

    path = ROOT / "configs" / "design_robust.yaml"
    d = design(load_design_spec(path))
    t0 = time.perf_counter()
    rep = run_robust(load_robust(path), d.values, progress=False)
    return {**rep.to_json(), "seconds": round(time.perf_counter() - t0, 1)}


def bench_coverage(repeats=100, n=100_000, ref_log2=24):
    from scipy.stats import qmc

    doc = {
        "name": "coverage",
        "base": "../configs/paper_basic.yaml",
        "model": "paper",
        "tolerances": {**IT9, "object.axle_length": "+/- 0.5 mm"},
        "requirements": {"R": "852 mm +/- 4 mm"},
        "n_samples": 1 << 17,
    }
    import yaml

    tspec = T.build_tolerance_spec(
        doc,
        root=ROOT / "sweeps",
        base_doc=yaml.safe_load((ROOT / "configs" / "paper_basic.yaml").read_text()),
        materials={"steel": {}},
    )
    req = tspec.requirements[0]

    def passes(u):
        x = tspec.nominal + T.deviations(tspec, u)
        rs, rb, L0 = x[:, 0], x[:, 1], x[:, 2]
        return req.holds(rs * L0 / (rb - rs))  # eq. (7)

    eng = qmc.Sobol(3, scramble=True, seed=12345)
    k = 0
    for _ in range(1 << (ref_log2 - 20)):
        k += int(passes(eng.random(1 << 20)).sum())
    ref = k / (1 << ref_log2)
    out = {"reference_yield": ref, "reference_samples": 1 << ref_log2, "repeats": repeats, "n": n}
    for kind in ("sobol", "iid"):
        for method in ("wilson", "exact"):
            covered, widths = 0, []
            for s in range(1, repeats + 1):
                if kind == "sobol":
                    u = qmc.Sobol(3, scramble=True, seed=s).random(n)
                else:
                    u = np.random.default_rng(s).random((n, 3))
                _, _, _, lo, hi = A.yield_of(passes(u), method=method)
                covered += lo <= ref <= hi
                widths.append(hi - lo)
            out[f"{kind}_{method}"] = {"covered": covered, "mean_width": float(np.mean(widths))}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object (the results) as the last line")
    ap.add_argument("--skip-robust", action="store_true", help="leave out the robust design (the slowest part)")
    args = ap.parse_args()
    pdm.setup_jax()
    mach = machine()
    print(f"# {describe(mach)}", file=sys.stderr)
    res = {"machine": mach}
    for name, f in (("coverage", bench_coverage), ("linearised_vs_mc", bench_linear), ("mc_vs_evaluate", bench_mc)):
        t0 = time.perf_counter()
        res[name] = f()
        print(f"{name}: {json.dumps(res[name], default=float)} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if not args.skip_robust:
        res["robust"] = bench_robust()
        print(f"robust: {json.dumps(res['robust'], default=float)}", file=sys.stderr)
    if args.json:
        print(json.dumps(res, default=float))


if __name__ == "__main__":
    main()

"""Coverage of the fit's 95% intervals when the data are not made by the fitted model (issue 12; recorded in
benchmarks/records/fit_coverage.md, not run in CI).

Each run: hidden "true" values drawn at random -- 1 or 2 free parameters among platform.slope, object.r_small and
object.axle_length, plus the release time (time offset) -- a 4 s run of the MuJoCo twin (native backend) in one
of the WORLDS below (contact settings that all differ from the base config's, which the model-form term uses), the
small wheel's centre and heading sampled at 30 Hz with 0.5-1 mm Gaussian noise (heading noise sqrt(2) sigma / L0,
what two tracked points L0 apart give), then ``pdm.inverse.fit.fit`` with the rolling model. Every candidate interval
(Gauss-Newton, HAC, moving-block bootstrap, each without and with the model-form term) is computed on the same
fit, so the methods are compared on the same runs.

Issue 22 modes: ``--random-worlds`` draws every run's contact world, frame rate, noise, object and 1-3 free
physical parameters from stated ranges (:func:`draw_random_setup`; evaluation seed ``EVAL_SEED``);
``--issue-cases`` re-makes the issue's two missed cases; ``--exact-cases`` the example's set-up with data made by
the rolling model itself and by the base-contact twin. ``--summarise FILE --markdown`` prints the tables
benchmarks/records/fit_coverage.md quotes (``--prior-sd S`` re-weights the model-form term at another prior amplitude).

    nice -n 5 python benchmarks/fit_coverage.py --n 100 [--seed 0] [--json] [--runs out.json]
    nice -n 5 python benchmarks/fit_coverage.py --random-worlds --n 60 --seed 2022 --runs out.json --json

Prints a table: per method and parameter the fraction of intervals that cover the truth and the median
half-width relative to the true value (time offset: in ms); ``--json`` prints one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# Contact / integration settings of the data-making twin: none equals the base config's (solref 4 ms, impratio 1,
# Euler, 0.5 ms), which is what the model-form term simulates.
WORLDS = [
    {"twin.solref_timeconst": 0.002},
    {"twin.solref_timeconst": 0.008},
    {"twin.impratio": 10.0},
    {"twin.integrator": "implicitfast", "twin.timestep": 0.00025},
    {"twin.integrator": "rk4", "twin.timestep": 0.001},
]
# Worlds never used while the interval method was designed (2026-12-15): a held-out check, ``--held-out``.
HELD_OUT_WORLDS = [
    {"twin.impratio": 4.0},
    {"twin.solref_timeconst": 0.016},
    {"twin.solref_dampratio": 0.5},
    {"twin.impratio": 25.0, "twin.solref_timeconst": 0.003},
]
PARAMS = {  # name: (low, high) of the hidden value [SI], fit bounds, display scale and unit
    "platform.slope": ((math.radians(2.0), math.radians(3.5)), ("1 deg", "5 deg"), 180 / math.pi, "deg"),
    "object.r_small": ((0.028, 0.032), ("25 mm", "35 mm"), 1e3, "mm"),
    "object.axle_length": ((0.19, 0.24), ("150 mm", "300 mm"), 1e3, "mm"),
}
DURATION, FPS = 4.0, 30.0


def make_run(rng, i: int, tmp: Path, base, worlds=None, noise=(0.5e-3, 1.0e-3)):
    """One run of the fixed-world study: world ``i mod len(worlds)``, 1-2 free parameters of PARAMS, 30 Hz, noise
    sigma uniform in ``noise`` [m]."""
    worlds = worlds or WORLDS
    world = worlds[i % len(worlds)]
    names = list(PARAMS)
    k = int(rng.integers(1, 3))
    free_names = sorted(rng.choice(names, size=k, replace=False).tolist(), key=names.index)
    truth = {n: float(rng.uniform(*PARAMS[n][0])) for n in free_names}
    tau = float(rng.uniform(0.0, 1 / FPS))
    sigma = float(rng.uniform(*noise))
    return _tracked_run(rng, i, tmp, base, world, truth, tau, sigma, FPS, {})


# Random-world mode (issue 22): contact worlds drawn from stated ranges, never the base config's settings exactly.
# Every quantity is drawn per run (log-uniform where the range spans a factor > 3).
RANDOM_RANGES = {
    "twin.cone": ("pyramidal", "elliptic"),
    "twin.timestep": (1e-4, 2e-3),  # s, log-uniform
    "twin.impratio": (1.0, 25.0),  # log-uniform
    "twin.solref_timeconst": (2e-3, 20e-3),  # s, log-uniform
    "twin.solref_dampratio": (0.3, 1.5),  # uniform
}
NOISE_RANGE = (0.3e-3, 2e-3)  # m, log-uniform
FPS_CHOICES = (30.0, 60.0, 120.0, 240.0)  # a few frame rates (30-240 fps): each data length compiles once
DENSITIES = {"steel": 7975.0, "aluminium": 2700.0, "brass": 8601.6}  # kg/m^3: the object's known material
R_BIG_RANGE = (0.035, 0.042)  # m: the big wheel's radius (known, or free)
RANDOM_PARAMS = {
    **PARAMS,
    "object.r_big": ((0.035, 0.042), ("31 mm", "50 mm"), 1e3, "mm"),
}
# The issue's evaluation seed, fixed before the interval method was changed (2026-12-16) and never used to tune.
EVAL_SEED = 2022


def _log_uniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def draw_random_setup(rng) -> dict:
    """One random-world draw (in this order, so that a seed gives the same runs): the world (cone, time step,
    impratio, solref time constant, damping ratio), the frame rate, the noise, the object's material and big-wheel
    radius, 1-3 free physical parameters among slope, r_small, axle_length, r_big (not both radii: their difference
    sets the path, so with both free each is poorly identified), their hidden values and the release time."""
    cone = str(rng.choice(RANDOM_RANGES["twin.cone"]))
    world = {
        "twin.cone": cone,
        "twin.timestep": _log_uniform(rng, *RANDOM_RANGES["twin.timestep"]),
        "twin.impratio": _log_uniform(rng, *RANDOM_RANGES["twin.impratio"]),
        "twin.solref_timeconst": _log_uniform(rng, *RANDOM_RANGES["twin.solref_timeconst"]),
        "twin.solref_dampratio": float(rng.uniform(*RANDOM_RANGES["twin.solref_dampratio"])),
    }
    fps = float(rng.choice(FPS_CHOICES))
    sigma = _log_uniform(rng, *NOISE_RANGE)
    material = str(rng.choice(list(DENSITIES)))
    fixed = {"object.density": DENSITIES[material], "object.r_big": float(rng.uniform(*R_BIG_RANGE))}
    names = list(RANDOM_PARAMS)
    while True:
        k = int(rng.integers(1, 4))
        free_names = sorted(rng.choice(names, size=k, replace=False).tolist(), key=names.index)
        if not {"object.r_small", "object.r_big"} <= set(free_names):
            break
    truth = {n: float(rng.uniform(*RANDOM_PARAMS[n][0])) for n in free_names}
    if "object.r_big" in truth:
        fixed.pop("object.r_big")
    tau = float(rng.uniform(0.0, 1 / fps))
    return {
        "world": world,
        "fps": fps,
        "sigma": sigma,
        "material": material,
        "fixed": fixed,
        "truth": truth,
        "tau": tau,
    }


def make_random_run(rng, i: int, tmp: Path, base):
    """One run of the random-world study (:func:`draw_random_setup`), 2-4 free parameters with the time offset."""
    d = draw_random_setup(rng)
    run = _tracked_run(rng, i, tmp, base, d["world"], d["truth"], d["tau"], d["sigma"], d["fps"], d["fixed"])
    run.update(material=d["material"], fps=d["fps"], fixed=d["fixed"])
    return run


# The issue's two misses (issue 22, item 2): elliptic cones, 0.2 ms step, default solver, 30 Hz, 0.8 mm noise.
ISSUE_CASES = [
    {"truth": {"platform.slope": math.radians(3.5)}, "fixed": {"object.density": 2700.0, "object.r_big": 0.040}},
    {"truth": {"platform.slope": math.radians(2.9), "object.r_small": 0.030}, "fixed": {}},
]
ISSUE_WORLD = {"twin.cone": "elliptic", "twin.timestep": 2e-4}


def make_issue_run(rng, i: int, tmp: Path, base):
    """The issue's case ``i mod 2`` with a fresh noise draw and release time."""
    case = ISSUE_CASES[i % len(ISSUE_CASES)]
    tau = float(rng.uniform(0.0, 1 / FPS))
    run = _tracked_run(rng, i, tmp, base, ISSUE_WORLD, dict(case["truth"]), tau, 0.8e-3, FPS, dict(case["fixed"]))
    run.update(fps=FPS, fixed=case["fixed"])
    return run


def make_exact_run(rng, i: int, tmp: Path, base):
    """The example's set-up (configs/fit_tracked_basic.yaml: slope 2.7 deg, r_small 30 mm free, released at 21 ms,
    3.3 s at 30 fps, 0.5 mm and 0.5 deg noise) with fresh noise; even runs made by the rolling model itself (data it
    describes exactly), odd runs by the twin at the base config's contact."""
    truth = {"platform.slope": math.radians(2.7), "object.r_small": 0.030}
    maker = "rolling" if i % 2 == 0 else "twin"
    run = _tracked_run(
        rng, i, tmp, base, {}, truth, 0.021, 0.5e-3, FPS, {}, maker=maker, duration=3.3, sigma_h=math.radians(0.5)
    )
    run.update(fps=FPS, maker=maker)
    run["world"] = {"data": maker}
    return run


def _tracked_run(rng, i, tmp, base, world, truth, tau, sigma, fps, fixed, maker="twin", duration=None, sigma_h=None):
    """Make the data file of one run (the twin in ``world`` at ``truth`` + ``fixed``, sampled at ``fps`` with
    ``sigma`` noise, released at ``tau``) and its fit entry; ``fixed`` settings are known to the fit."""
    import pdm

    params = {**PARAMS, **RANDOM_PARAMS}
    p = pdm.replace(base, {**fixed, **truth, **world, "twin.backend": "mujoco"})
    L0 = float(p.object.axle_length)
    sigma_h = math.sqrt(2) * sigma / L0 if sigma_h is None else sigma_h
    duration = DURATION if duration is None else duration
    dur = duration + 0.1
    p = pdm.replace(p, {"simulation.duration": dur, "simulation.n_frames": round(dur / 0.002) + 1})
    t = np.arange(0.0, duration + 1e-9, 1 / fps)
    h, xyz = pdm.state_at(p, np.clip(t - tau, 0.0, None), maker)
    xy = np.asarray(xyz)[:, :2] + rng.normal(0.0, sigma, (t.size, 2))
    heading = np.asarray(h) + rng.normal(0.0, sigma_h, t.size)
    f = tmp / f"run{i}.csv"
    rows = [f"{a:.6f},{b * 1e3:.5f},{c * 1e3:.5f},{math.degrees(d):.6f}" for a, b, c, d in zip(t, *xy.T, heading)]
    f.write_text("t [s],x [mm],y [mm],heading [deg]\n" + "\n".join(rows) + "\n")
    free = {}
    for n in truth:
        sc, unit = params[n][2], params[n][3]
        init = truth[n] * (1 + rng.uniform(-0.03, 0.03))
        free[n] = {"initial": f"{init * sc:.9g} {unit}", "bounds": list(params[n][1])}
    entry = {
        "file": str(f),
        "label": "run",
        "noise": {"xy": f"{sigma * 1e3} mm", "heading": f"{math.degrees(sigma_h)} deg"},
        "time_offset": {"initial": "0 s", "bounds": ["-0.1 s", "0.1 s"]},
    }
    free_names = list(truth)
    truth = {**truth, "time_offset[run]": tau}
    return {"world": world, "free": free_names, "truth": truth, "sigma_xy": sigma, "entry": entry, "free_spec": free}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=100, help="number of runs (default 100)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--noise",
        nargs=2,
        type=float,
        default=(0.5, 1.0),
        metavar=("LO", "HI"),
        help="the fixed-world study's noise sigma, uniform from LO to HI mm (default 0.5 1)",
    )
    ap.add_argument("--json", action="store_true", help="print one JSON summary object as the last line")
    ap.add_argument("--runs", metavar="FILE.json", help="write every run's record here")
    ap.add_argument("--summarise", metavar="FILE.json", help="only summarise the records of an earlier --runs file")
    ap.add_argument(
        "--markdown",
        action="store_true",
        help="with --summarise: print the tables benchmarks/records/fit_coverage.md quotes (ar1 family and gauss-newton)",
    )
    ap.add_argument("--before", action="store_true", help="with --markdown: records made before issue 22")
    ap.add_argument(
        "--prior-sd",
        type=float,
        action="append",
        default=[],
        metavar="S",
        help="with --summarise: also the model-form term re-weighted with prior amplitude S (candidate ar1+mf(S))",
    )
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--held-out", action="store_true", help="draw the data from HELD_OUT_WORLDS instead")
    mode.add_argument(
        "--random-worlds",
        action="store_true",
        help=f"draw every run's contact world, frame rate, noise and object at random (evaluation seed {EVAL_SEED})",
    )
    mode.add_argument("--issue-cases", action="store_true", help="the issue's two missed cases, fresh noise per run")
    mode.add_argument(
        "--exact-cases",
        action="store_true",
        help="the example's set-up, made alternately by the rolling model itself and by the base-contact twin",
    )
    args = ap.parse_args(argv)
    if args.summarise:
        records = json.loads(Path(args.summarise).read_text())
        for sd in args.prior_sd:
            reweight(records, sd)
        summary = summarise(records)
        summary.update(n_runs=len(records), seconds=sum(r["seconds"] for r in records))
        print_table(summary)
        if args.markdown and records and "maker" in records[0]:
            print("\n".join(exact_table(records)))
            print("\n".join(member_table(records)))
        elif args.markdown:
            n_ok = sum(r["converged"] for r in records)
            print(f"\n{len(records)} runs, {n_ok} converged, {summary['warned']} of them warned")
            for key in ("methods", "methods_unwarned", "methods_warned"):
                if not summary[key]:
                    continue
                print(f"\n{key}:")
                rows = MARKDOWN_ROWS_BEFORE if args.before else TUNING_ROWS if args.prior_sd else MARKDOWN_ROWS
                print("\n".join(markdown_table(summary[key], rows)))
        if args.json:
            print(json.dumps(summary, default=float))
        return 0

    import pdm

    pdm.setup_jax()  # float64 and the persistent compilation cache (each data length compiles once)
    from pdm.inverse import fit as _fit
    from pdm.io.specs import build_fit_problem

    base = pdm.load_config(ROOT / "configs" / "paper_basic.yaml")
    rng = np.random.default_rng(args.seed)
    records = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmpd:
        for i in range(args.n):
            if args.random_worlds:
                run = make_random_run(rng, i, Path(tmpd), base)
            elif args.issue_cases:
                run = make_issue_run(rng, i, Path(tmpd), base)
            elif args.exact_cases:
                run = make_exact_run(rng, i, Path(tmpd), base)
            else:
                run = make_run(
                    rng,
                    i,
                    Path(tmpd),
                    base,
                    HELD_OUT_WORLDS if args.held_out else None,
                    tuple(1e-3 * v for v in args.noise),
                )
            ts = time.perf_counter()
            known = pdm.replace(base, run.get("fixed") or {})  # the object's known settings, not the world's contact
            prob = build_fit_problem(known, [run["entry"]], run["free_spec"])  # the default intervals
            # ... and every other method's beside them (the fit computes only the chosen one unless asked)
            prob = dataclasses.replace(prob, intervals={**prob.intervals, "candidates": "all"})
            res = _fit.fit(prob)
            unc = res.uncertainty
            rec = {
                "i": i,
                "world": run["world"],
                "free": run["free"],
                "truth": run["truth"],
                "sigma_xy": run["sigma_xy"],
                **{k: run[k] for k in ("fps", "material", "fixed", "maker") if k in run},
                "values": res.values,
                "converged": res.converged,
                "message": res.message,
                "seconds": time.perf_counter() - ts,
                "lag1_max": max(v.lag1 for v in unc.diagnostics["run"].components().values()),
                "warning": unc.warning is not None,
                "bandwidth": unc.bandwidth,
                "model_form": None
                if unc.model_form is None
                else {
                    k: dict(zip(res.names, np.asarray(v).tolist()))
                    for k, v in {"max": unc.model_form.shift, **unc.model_form.shifts}.items()
                },
                "model_form_scale": None if unc.model_form is None else unc.model_form.previous_scale,
                "discrepancy": _discrepancy_record(res, unc),
                "ci95": {c: dict(zip(res.names, v.ci95)) for c, v in unc.candidates.items()},
            }
            records.append(rec)
            if args.runs:  # after every run, so that an interrupted study keeps what it has
                Path(args.runs).write_text(json.dumps(records, indent=1, default=float) + "\n")
            err = {k: res.values[k] - v for k, v in run["truth"].items()}
            print(
                f"[{i + 1}/{args.n}] {time.perf_counter() - t0:6.0f} s  {rec['seconds']:4.1f} s/fit  "
                + " ".join(f"{k.split('.')[-1]}:{e / abs(run['truth'][k]) * 100:+.2f}%" for k, e in err.items())
                + f"  lag1 {rec['lag1_max']:.2f}",
                file=sys.stderr,
                flush=True,
            )
    summary = summarise(records)
    summary["n_runs"] = len(records)
    summary["seconds"] = time.perf_counter() - t0
    print_table(summary)
    if args.runs:
        Path(args.runs).write_text(json.dumps(records, indent=1, default=float) + "\n")
    if args.json:
        print(json.dumps(summary, default=float))
    return 0


def _discrepancy_record(res, unc):
    """What re-weighting the model-form term needs (:func:`reweight`): the statistical covariance, the members'
    shifts, pattern Gram matrix, projections of the residuals, the bounds, the 95% quantile (None: no such term)."""
    mf = unc.model_form
    if mf is None:
        return None
    from scipy import stats

    prob = res.problem
    return {
        "names": res.names,
        "x": np.asarray(res.x).tolist(),
        "cov_stat": np.asarray(unc.covariance_statistical).tolist(),
        "members": list(mf.shifts),
        "shifts": np.stack([np.asarray(v) for v in mf.shifts.values()]).tolist(),
        "gram": np.asarray(mf.gram).tolist(),
        "proj": np.asarray(mf.proj).tolist(),
        "rr": mf.rr,
        "m": res.m,
        "bounds": [(f.lower, f.upper) for f in prob.free],
        "q": float(stats.t.ppf(0.975, res.m - res.n)),
    }


def reweight(records, prior_sd: float) -> None:
    """Add the candidates ``ar1+mf(<prior_sd>)`` and ``ar1+mf-centred(<prior_sd>)`` to every record with a
    discrepancy record: the statistical (ar1) covariance plus :func:`pdm.inverse.stats.discrepancy_from_gram` at
    that prior amplitude; the centred variant moves the interval's centre by the posterior mean bias -S^T mu and
    keeps only the posterior spread S^T C S (a bias correction, tried and not kept)."""
    from pdm.inverse import stats

    for r in records:
        d = r.get("discrepancy")
        if not d:
            continue
        disc = stats.discrepancy_from_gram(d["shifts"], d["gram"], d["proj"], d["rr"], d["m"], len(d["x"]), prior_sd)
        ci, _ = stats.intervals(d["x"], np.asarray(d["cov_stat"]) + disc.covariance, d["bounds"], d["q"])
        r["ci95"][f"ar1+mf({prior_sd:g})"] = dict(zip(d["names"], ci))
        S, G = np.asarray(d["shifts"]), np.asarray(d["gram"])
        C = np.linalg.inv(G / disc.noise + np.eye(len(G)) / prior_sd**2)
        centre = np.asarray(d["x"]) - S.T @ disc.amplitude
        ci, _ = stats.intervals(centre, np.asarray(d["cov_stat"]) + S.T @ C @ S, d["bounds"], d["q"])
        r["ci95"][f"ar1+mf-centred({prior_sd:g})"] = dict(zip(d["names"], ci))


def summarise(records) -> dict:
    """Per method and parameter: n, coverage (fraction of 95% intervals containing the truth), median relative
    half-width (time offset: median half-width in s), over all converged runs (``methods``) and over those whose fit gave
    no residual-structure warning (``methods_unwarned``); plus per-world coverage of every method (all
    parameters) and the number of warned runs."""
    ok = [r for r in records if r["converged"]]  # a fit that says it did not converge gives no interval to trust
    out = {
        "methods": _per_method(ok),
        "methods_unwarned": _per_method([r for r in ok if not r["warning"]]),
        "methods_warned": _per_method([r for r in ok if r["warning"]]),
    }
    out.update(_worlds(ok))
    out["converged"] = sum(r["converged"] for r in records)
    out["warned"] = sum(r["warning"] for r in ok)
    return out


def _per_method(records) -> dict:
    methods = sorted({c for r in records for c in r["ci95"]})
    params = [*RANDOM_PARAMS, "time_offset[run]"]
    res = {}
    for m in methods:
        per = {}
        for p in params:
            cov, width = [], []
            for r in records:
                if p not in r["truth"] or m not in r["ci95"]:
                    continue
                lo, hi = r["ci95"][m][p]
                v = r["truth"][p]
                cov.append(lo <= v <= hi)
                hw = 0.5 * (hi - lo)
                width.append(hw if p.startswith("time_offset") else hw / abs(v))
            if cov:
                per[p] = {"n": len(cov), "coverage": float(np.mean(cov)), "median_half_width": float(np.median(width))}
        res[m] = per
    return res


def _worlds(records) -> dict:
    methods = sorted({c for r in records for c in r["ci95"]})
    out = {"worlds": {}}
    seen = []
    for r in records:
        if _world_class(r, records) not in seen:
            seen.append(_world_class(r, records))
    for key in seen:
        rs = [r for r in records if _world_class(r, records) == key]
        out["worlds"][key] = {
            m: float(
                np.mean([r["ci95"][m][p][0] <= r["truth"][p] <= r["ci95"][m][p][1] for r in rs for p in r["truth"]])
            )
            for m in methods
            if rs and all(m in r["ci95"] for r in rs)
        }
        out["worlds"][key]["max_abs_rel_error"] = float(
            max(
                (
                    abs(r["values"][p] - r["truth"][p]) / abs(r["truth"][p])
                    for r in rs
                    for p in r["truth"]
                    if "[" not in p
                ),
                default=0.0,
            )
        )
        out["worlds"][key]["warned"] = f"{sum(r['warning'] for r in rs)}/{len(rs)}"
    return out


def _world_class(r, records) -> str:
    """The world a record belongs to in the per-world table: its settings in the fixed-world studies; in the
    random-world study (every world different) its cone and whether impratio is below or above 5."""
    w = r["world"]
    if "twin.impratio" in w and "twin.cone" in w and len({json.dumps(x["world"]) for x in records}) > 10:
        return f"cone={w['twin.cone']}, impratio {'< 5' if w['twin.impratio'] < 5 else '>= 5'}"
    return ", ".join(f"{k.split('.')[-1]}={v}" for k, v in w.items())


MARKDOWN_ROWS = {
    "gauss-newton": "gauss-newton",
    "ar1": "ar1",
    "ar1+model-form-base": "ar1+model-form-base",
    "ar1+model-form-solref": "ar1+model-form-solref (issue 12's term)",
    "ar1+model-form-unscaled": "ar1+model-form-unscaled",
    "ar1+model-form": "**ar1+model-form** (default)",
}


# The tuning table: the default at prior amplitude 1 and the re-weighted candidates (``--prior-sd``).
TUNING_ROWS = {
    "ar1+mf(0.3)": "prior amplitude 0.3",
    "ar1+mf(0.5)": "prior amplitude 0.5",
    "ar1+mf(0.7)": "prior amplitude 0.7",
    "ar1+mf-centred(1)": "prior amplitude 1, centre moved by the posterior bias (not kept)",
    "ar1+model-form": "**prior amplitude 1** (default)",
}
# The same rows for records made before issue 22 (then "ar1+model-form" was issue 12's scaled term).
MARKDOWN_ROWS_BEFORE = {
    "gauss-newton": "gauss-newton",
    "ar1": "ar1",
    "ar1+model-form-base": "ar1+model-form-base",
    "ar1+model-form-unscaled": "ar1+model-form-unscaled",
    "ar1+model-form": "**ar1+model-form** (issue 12's default)",
}


def markdown_table(methods: dict, names: dict, params=None) -> list[str]:
    """Markdown lines of a coverage table (what benchmarks/records/fit_coverage.md quotes; tests/test_benchmarks.py checks
    that the file contains them): one row per ``names`` entry {method: label}, one column per parameter with
    "coverage%, median half-width" (time offset in ms), n in the header; parameters without runs are left out."""
    params = params or [p for p in [*RANDOM_PARAMS, "time_offset[run]"] if any(p in methods[m] for m in names)]
    first = next(m for m in names if m in methods)
    head = ["method"] + [
        f"{'time offset' if p.startswith('time') else p.split('.')[-1]} (n {methods[first][p]['n']})"
        if p in methods[first]
        else p.split(".")[-1]
        for p in params
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m, label in names.items():
        if m not in methods:
            continue
        cells = []
        for p in params:
            e = methods[m].get(p)
            if e is None:
                cells.append("--")
                continue
            hw = e["median_half_width"]
            w = f"{hw * 1e3:.3g} ms" if p.startswith("time") else f"{100 * hw:.3g}%"
            cells.append(f"{100 * e['coverage']:.0f}%, {w}")
        lines.append("| " + " | ".join([label, *cells]) + " |")
    return lines


EXACT_ROWS = {
    "ar1": "statistical (ar1)",
    "ar1+model-form-solref": "issue 12's term",
    "ar1+model-form": "**default** (contact bracket, weighted)",
}


def exact_table(records) -> list[str]:
    """Markdown rows of the ``--exact-cases`` table: per run (data made by the rolling model or the twin), the
    r_small and slope errors and, per method, the 95% half-widths and whether they cover the truth."""
    lines = [
        "| run | data made by | r_small error | slope error | method | r_small half-width | slope half-width |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in records:
        t = r["truth"]
        er = (r["values"]["object.r_small"] - t["object.r_small"]) * 1e6
        es = math.degrees(r["values"]["platform.slope"] - t["platform.slope"])
        for m, label in EXACT_ROWS.items():
            cells = []
            for p, sc, unit in (("object.r_small", 1e6, "um"), ("platform.slope", 180 / math.pi, "deg")):
                lo, hi = r["ci95"][m][p]
                ok = "" if lo <= t[p] <= hi else " (misses)"
                cells.append(f"{0.5 * (hi - lo) * sc:.3g} {unit}{ok}")
            lines.append(
                f"| {r['i']} | {r['maker']} | {er:+.1f} um | {es:+.4f} deg | {label} | " + " | ".join(cells) + " |"
            )
    return lines


def member_table(records) -> list[str]:
    """Markdown rows for the ``--exact-cases`` runs: per contact-bracket member, the median over runs of its residual
    pattern's sum of squares (squared sigmas: what the data could see of it), of its r_small and slope shifts, and
    of the posterior amplitude's standard deviation (1 = the prior: the data say nothing about it)."""
    from pdm.inverse import stats

    ds = [r["discrepancy"] for r in records if r.get("discrepancy")]
    lines = ["| member | visible (sigma^2) | r_small shift | slope shift | amplitude sd |", "|---|---|---|---|---|"]
    sds = [stats.discrepancy_from_gram(d["shifts"], d["gram"], d["proj"], d["rr"], d["m"], len(d["x"])) for d in ds]
    for k, name in enumerate(ds[0]["members"]):
        vis = np.median([d["gram"][k][k] for d in ds])
        jr, js = ds[0]["names"].index("object.r_small"), ds[0]["names"].index("platform.slope")
        sr = np.median([abs(d["shifts"][k][jr]) for d in ds]) * 1e6
        ss = math.degrees(np.median([abs(d["shifts"][k][js]) for d in ds]))
        asd = np.median([s.amplitude_sd[k] for s in sds])
        lines.append(f"| {name} | {vis:.3g} | {sr:.3g} um | {ss:.2g} deg | {asd:.2f} |")
    return lines


def print_table(summary):
    print(
        f"{summary['n_runs']} runs, {summary['converged']} converged, {summary['warned']} with a residual-structure"
        f" warning, {summary['seconds']:.0f} s"
    )
    for key, title in (("methods", "all runs"), ("methods_unwarned", "runs without a warning")):
        print(f"{title}: coverage of the 95% intervals (n) and median half-width")
        _table(summary[key])
    print("coverage per world (all parameters):")
    for w, d in summary["worlds"].items():
        print(
            f"  {w}: "
            + ", ".join(
                f"max |err| {100 * v:.2f}%"
                if m == "max_abs_rel_error"
                else f"warned {v}"
                if m == "warned"
                else f"{m} {100 * v:.0f}%"
                for m, v in d.items()
                if m in ("gauss-newton", "max_abs_rel_error", "warned") or m.startswith("ar1")
            )
        )


def _table(methods):
    params = [*RANDOM_PARAMS, "time_offset[run]"]
    print("method".ljust(30) + "".join(p.split(".")[-1].ljust(26) for p in params))
    for m, per in methods.items():
        cells = []
        for p in params:
            if p not in per:
                cells.append("-".ljust(26))
                continue
            e = per[p]
            w = (
                f"{e['median_half_width'] * 1e3:.3g} ms"
                if p.startswith("time")
                else f"{100 * e['median_half_width']:.3g}%"
            )
            cells.append(f"{100 * e['coverage']:.0f}% (n {e['n']}) hw {w}".ljust(26))
        print(m.ljust(30) + "".join(cells))


if __name__ == "__main__":
    sys.exit(main())

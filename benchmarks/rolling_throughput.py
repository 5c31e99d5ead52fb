"""Throughput of the exact rolling model: combinations/s for all metrics in float64, against two baselines
computed in the same run, and the cost of the full Jacobian relative to one forward evaluation.

Baselines (same physics, same metrics: t_quarter, R_max over the duration, a0, mu_required_max):
* SciPy: a Python loop of ``solve_ivp`` (DOP853, events at theta = pi/2 and at the turning point) per
  combination, tolerances tightened until t_quarter is within rtol 1e-6 of the exact value;
* NumPy: the whole batch stepped at once with RK4 on a fixed grid, dt chosen for rtol 1e-6 on t_quarter.

* NumPy closed form: the undamped pendulum's t_quarter = sqrt(J / 2G) int_0^{pi/2} sin^{-1/2} (the exact value
  without rolling resistance), vectorised over the whole batch, geometry included: the floor of what any
  evaluation of this design space costs.

Usage: python benchmarks/rolling_throughput.py [--sizes 1000 10000 100000 1000000] [--scipy-n 200] [--rounds 7]
       [--only throughput,scipy,numpy,closed_form,jacobian] [--json]
Targets (issue 30, 2 cores): 1e6 combinations <= 25x the NumPy closed form; >= 2000x the SciPy loop;
pdm.jacobian <= 2x pdm.evaluate (8 metrics x 12 parameters, >= JAC_MIN_ROWS rows). Timed comparisons are interleaved
round by round (benchmarks/_timing.py): each ratio is the median of per-round ratios, given with its min/max, IQR
and the relative change it resolves. ``--json`` prints one JSON object (times, ratios with spread, targets, machine)
as the last line.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")  # both cores: one device each

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from _machine import describe, machine  # noqa: E402
from _timing import interleaved, paired_ratio, summary  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

import pdm  # noqa: E402
from pdm.core.derivatives import plain_ad  # noqa: E402

G0 = 9.80665
PATHS = [p for p in pdm.leaf_paths() if not p.startswith(("twin.", "penalty."))]  # the 12 physical ones


def design(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """A design space around the paper's object (slope 0.5-5 deg, r_small 24-34 mm, r_big 36-40 mm, b 15-40 mm,
    L0 150-300 mm, density 400-9000 kg/m^3)."""
    rng = np.random.default_rng(seed)
    return {
        "platform.slope": np.radians(rng.uniform(0.5, 5.0, n)),
        "object.r_small": rng.uniform(0.024, 0.034, n),
        "object.r_big": rng.uniform(0.036, 0.040, n),
        "object.wheel_width": rng.uniform(0.015, 0.040, n),
        "object.axle_length": rng.uniform(0.15, 0.30, n),
        "object.density": rng.uniform(400.0, 9000.0, n),
    }


# ------------------------------------------------------------------------------------ NumPy physics (baselines)
def np_dynamics(v: dict[str, np.ndarray], rr: float = 0.0):
    """Coefficients of J theta'' = G cos(theta) - C(H0 + H1 sin(theta) + H2 theta'^2) (see pdm.models.rolling), NumPy."""
    rs, rb, b, L0, rho, beta = (
        v["object.r_small"],
        v["object.r_big"],
        v["object.wheel_width"],
        v["object.axle_length"],
        v["object.density"],
        v["platform.slope"],
    )
    q = (rb - rs) / L0
    alpha = np.arctan(np.sqrt(2 * q**2 / (1 + np.sqrt(1 + 4 * q**2))))
    ca, sa = np.cos(alpha), np.sin(alpha)
    ms, mb = rho * np.pi * rs**2 * b, rho * np.pi * rb**2 * b
    M = ms + mb
    ss = rs * ca / sa + b / 2
    sb = ss + L0 / ca
    sG = (ms * ss + mb * sb) / M
    Ia = 0.5 * (ms * rs**2 + mb * rb**2)
    It = ms * (3 * rs**2 + b**2) / 12 + ms * ss**2 + mb * (3 * rb**2 + b**2) / 12 + mb * sb**2
    J = ca**2 * (Ia * (ca / sa) ** 2 + It)
    dG, zG = sG * ca, sG * sa
    G = M * G0 * np.sin(beta) * dG
    I31 = (Ia - It) * ca * sa
    cot = ca / sa
    return dict(
        J=J, G=G, C=rr * ca, H0=M * G0 * dG * np.cos(beta), H1=M * G0 * zG * np.sin(beta), H2=It * cot + I31 * cot**2,
        M=M, dG=dG, beta=beta, rho_s=rs / sa, rho_b=rb / sa, I31=I31, cot=cot, us=ss * ca, R=rs * L0 / (rb - rs),
    )  # fmt: skip


def np_mu(d, th, w, thdd):
    """Least-friction requirement of the two wheels (the same split as pdm.models.rolling), NumPy, any shape."""
    Mg = d["M"] * G0
    n_sum = Mg * np.cos(d["beta"])
    rn = d["H0"] + d["H1"] * np.sin(th) + d["H2"] * w
    Nb = (rn - d["rho_s"] * n_sum) / (d["rho_b"] - d["rho_s"])
    Ns = n_sum - Nb
    fs = d["M"] * d["dG"] * thdd - Mg * np.sin(d["beta"]) * np.cos(th)
    rf = -d["I31"] * d["cot"] * thdd - Mg * d["dG"] * np.sin(d["beta"]) * np.cos(th)
    f2b = (rf - d["rho_s"] * fs) / (d["rho_b"] - d["rho_s"])
    f2s = fs - f2b
    F1 = -Mg * np.sin(d["beta"]) * np.sin(th) - d["M"] * d["dG"] * w
    # minimise max(|(x, f2s)|/Ns, |(F1-x, f2b)|/Nb) over x by a bounded 1-D search (ternary, 60 steps)
    lo, hi = np.minimum(0, F1), np.maximum(0, F1)
    for _ in range(60):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        g1 = np.maximum(np.hypot(m1, f2s) / Ns, np.hypot(F1 - m1, f2b) / Nb)
        g2 = np.maximum(np.hypot(m2, f2s) / Ns, np.hypot(F1 - m2, f2b) / Nb)
        lo, hi = np.where(g1 < g2, lo, m1), np.where(g1 < g2, m2, hi)
    x = 0.5 * (lo + hi)
    return np.maximum(np.hypot(x, f2s) / Ns, np.hypot(F1 - x, f2b) / Nb)


def scipy_one(d: dict, T: float, rtol: float):
    """One combination with solve_ivp: t_quarter (event), theta at T (or at the turning point), R_max, a0, mu."""

    def rhs(t, y):
        th, om = y
        return [om, (d["G"] * np.cos(th) - d["C"] * (d["H0"] + d["H1"] * np.sin(th) + d["H2"] * om**2)) / d["J"]]

    quarter = lambda t, y: y[0] - np.pi / 2  # noqa: E731
    turn = lambda t, y: y[1] if t > 0 else 1.0  # noqa: E731
    turn.terminal, turn.direction = True, -1
    # integrate to the turning point (t_quarter may come after the duration T); theta at T from dense output
    sol = solve_ivp(rhs, (0, 10 * T), [0.0, 0.0], method="DOP853", rtol=rtol, atol=rtol * 1e-3,
                    events=[quarter, turn], dense_output=True)  # fmt: skip
    tq = sol.t_events[0][0] if len(sol.t_events[0]) else np.inf
    th_peak = sol.sol(min(T, sol.t[-1]))[0]
    us, R = d["us"], d["R"]
    r_max = np.hypot(R - us * (1 - np.cos(th_peak)), us * np.sin(th_peak))
    ths = np.linspace(0, np.pi / 2, 13)
    tt = np.linspace(0, min(tq, sol.t[-1]), 200)
    th_t, om_t = sol.sol(tt)
    th_i = np.interp(ths, th_t, th_t)
    w_i = np.interp(ths, th_t, om_t**2)
    thdd = (d["G"] * np.cos(th_i) - d["C"] * (d["H0"] + d["H1"] * np.sin(th_i) + d["H2"] * w_i)) / d["J"]
    mu = np_mu({k: v for k, v in d.items()}, th_i, w_i, thdd).max()
    a0 = d["dG"] * d["G"] / d["J"]
    return tq, r_max, a0, mu


def numpy_batch(v: dict, T: float, dt: float):
    """All combinations at once: RK4 on a fixed grid, t_quarter by interpolating the crossing."""
    d = np_dynamics(v)
    n = len(v["platform.slope"])
    th, om = np.zeros(n), np.zeros(n)
    tq = np.full(n, np.inf)
    acc = lambda th, om: (d["G"] * np.cos(th) - d["C"] * (d["H0"] + d["H1"] * np.sin(th) + d["H2"] * om**2)) / d["J"]  # noqa: E731
    mu = np.zeros(n)
    t = 0.0
    th_T = None
    for k in range(round(3 * T / dt)):  # long enough for every t_quarter of the design space
        k1t, k1o = om, acc(th, om)
        k2t, k2o = om + 0.5 * dt * k1o, acc(th + 0.5 * dt * k1t, om + 0.5 * dt * k1o)
        k3t, k3o = om + 0.5 * dt * k2o, acc(th + 0.5 * dt * k2t, om + 0.5 * dt * k2o)
        k4t, k4o = om + dt * k3o, acc(th + dt * k3t, om + dt * k3o)
        th_n = th + dt / 6 * (k1t + 2 * k2t + 2 * k3t + k4t)
        om_n = np.maximum(om + dt / 6 * (k1o + 2 * k2o + 2 * k3o + k4o), 0.0)
        cross = (th < np.pi / 2) & (th_n >= np.pi / 2)
        tq = np.where(cross, t + dt * (np.pi / 2 - th) / np.maximum(th_n - th, 1e-300), tq)
        th, om, t = np.where(om_n > 0, th_n, th), om_n, t + dt
        first_half = th <= np.pi / 2
        mu = np.where(first_half, np.maximum(mu, np_mu(d, th, om**2, acc(th, om))), mu) if k % 50 == 0 else mu
        if th_T is None and t >= T - 1e-12:
            th_T = th.copy()
    us, R = d["us"], d["R"]
    r_max = np.hypot(R - us * (1 - np.cos(th_T)), us * np.sin(th_T))
    return tq, r_max, mu


# int_0^{pi/2} sin(theta)^{-1/2} dtheta = sqrt(pi) Gamma(1/4) / (2 Gamma(3/4))
K_QUARTER = math.sqrt(math.pi) * math.gamma(0.25) / (2 * math.gamma(0.75))


def numpy_closed_form(v: dict) -> np.ndarray:
    """t_quarter of the undamped motion, J theta'' = G cos(theta), for the whole batch: sqrt(J / 2G) K."""
    d = np_dynamics(v)
    return np.sqrt(d["J"] / (2 * d["G"])) * K_QUARTER


# --------------------------------------------------------------------------------------------------------- main
#: The smallest Jacobian batch whose ratio this script states: below it a forward call is a few tens of ms and the
#: per-call dispatch and the timer's jitter are a large part of the ratio (measured spread: benchmarks/README.md).
JAC_MIN_ROWS = 32768
SECTIONS = ("throughput", "scipy", "numpy", "closed_form", "jacobian")


def _ratio_line(name, r):
    return (f"{name}: median {r['median']:.2f}x (min {r['min']:.2f}, max {r['max']:.2f}, IQR {r['q1']:.2f}-{r['q3']:.2f}"
            f" over {r['n']} interleaved rounds; resolves changes > {100 * r['resolution']:.0f} %)")  # fmt: skip


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--scipy-n", type=int, default=200)
    ap.add_argument("--numpy-n", type=int, default=10_000)
    ap.add_argument("--jac-n", type=int, default=JAC_MIN_ROWS)  # a multiple of the engine's blocks
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds of every timed comparison")
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"comma-separated subset of {','.join(SECTIONS)}")
    ap.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = ap.parse_args()
    only = {s.strip() for s in args.only.split(",") if s.strip()}
    if only - set(SECTIONS):
        ap.error(f"--only: unknown section {sorted(only - set(SECTIONS))[0]!r} (known: {', '.join(SECTIONS)})")
    print(f"machine: {describe(machine())}")
    base = pdm.load_config(os.path.join(os.path.dirname(__file__), "..", "configs", "paper_basic.yaml"))
    T = float(base.simulation.duration)
    out = {"script": "rolling_throughput", "machine": machine(), "rounds": args.rounds, "sections": sorted(only)}
    targets = {"ratio_to_closed_form_max": 25, "ratio_vs_scipy_min": 2000, "jacobian_over_forward_max": 2}
    met = {}

    rates = {}
    if only & {"throughput", "scipy", "numpy"}:
        print("\n== pdm rolling model, all metrics, float64 ==")
        for n in args.sizes:
            b, axes = pdm.batch(base, design(n))
            t_compile0 = time.perf_counter()
            jax.block_until_ready(pdm.evaluate(b, axes, "rolling"))
            first = time.perf_counter() - t_compile0
            ts = interleaved({"pdm": lambda b=b, axes=axes: pdm.evaluate(b, axes, "rolling")}, args.rounds, warm=False)
            best = summary(ts["pdm"])["median"]
            rates[n] = n / best
            print(
                f"N={n:>9,d}  first call {first:7.3f} s  steady {best:7.3f} s (median)  {n / best:12,.0f} combinations/s"
            )
        out["steady_s"] = {str(n): n / r for n, r in rates.items()}
        out["combinations_per_s"] = {str(n): r for n, r in rates.items()}
    nbig = max(args.sizes)

    if "scipy" in only:
        # Accuracy reference for the baselines: the exact metrics of the first combinations.
        ns = args.scipy_n
        v = design(ns, seed=1)
        b, axes = pdm.batch(base, v)
        exact = pdm.evaluate(b, axes, "rolling")
        d = np_dynamics(v)
        print(f"\n== SciPy solve_ivp loop ({ns} combinations) ==")
        for rtol in (1e-5, 1e-6, 1e-7, 1e-8):  # the loosest tolerance that meets rtol 1e-6 on t_quarter
            t0 = time.perf_counter()
            res = [scipy_one({k: (x[i] if np.ndim(x) else x) for k, x in d.items()}, T, rtol) for i in range(ns)]
            dt_scipy = time.perf_counter() - t0
            err = np.max(np.abs(np.array([r[0] for r in res]) / np.asarray(exact.t_quarter) - 1))
            print(f"rtol {rtol:g}: {ns / dt_scipy:10,.0f} combinations/s, max rel. error of t_quarter {err:.1e}")
            if err < 1e-6:
                break
        scipy_rate = ns / dt_scipy
        out.update(scipy_rate=scipy_rate, ratio_vs_scipy=rates[nbig] / scipy_rate)
        met["scipy"] = out["ratio_vs_scipy"] >= targets["ratio_vs_scipy_min"]
        print(f"pdm / SciPy loop : {rates[nbig] / scipy_rate:10,.0f}x (target >= 2000x)")

    if "numpy" in only:
        nn = args.numpy_n
        v = design(nn, seed=2)
        b, axes = pdm.batch(base, v)
        exact_t = np.asarray(pdm.evaluate(b, axes, "rolling").t_quarter)
        print(f"\n== vectorised NumPy RK4 ({nn:,d} combinations) ==")
        for dt in (0.05, 0.02, 0.01, 0.005):
            t0 = time.perf_counter()
            tq, _, _ = numpy_batch(v, T, dt)
            dt_np = time.perf_counter() - t0
            err = np.max(np.abs(tq / exact_t - 1))
            print(f"dt {dt:g} s: {nn / dt_np:10,.0f} combinations/s, max rel. error of t_quarter {err:.1e}")
            if err < 1e-6:
                break
        numpy_rate = nn / dt_np
        out.update(numpy_rk4_rate=numpy_rate, ratio_vs_numpy_rk4=rates[nbig] / numpy_rate)
        print(f"pdm / NumPy RK4  : {rates[nbig] / numpy_rate:10,.1f}x")

    if "closed_form" in only:
        # pdm at N = max(sizes) and the NumPy closed form on the same rows, interleaved round by round
        v = design(nbig)
        b, axes = pdm.batch(base, v)
        ts = interleaved(
            {"pdm": lambda: pdm.evaluate(b, axes, "rolling"), "closed_form": lambda: numpy_closed_form(v)}, args.rounds
        )
        tq_cf = numpy_closed_form(v)
        k = min(nbig, 10_000)  # the first k combinations of the same design (design(k) would draw other values)
        bk, axk = pdm.batch(base, {name: x[:k] for name, x in v.items()})
        err_cf = np.max(np.abs(tq_cf[:k] / np.asarray(pdm.evaluate(bk, axk, "rolling").t_quarter) - 1))
        r = paired_ratio(ts["pdm"], ts["closed_form"])
        print(f"\n== pdm (N={nbig:,d}) against the vectorised NumPy closed-form pendulum t_quarter, same rows ==")
        print(f"pdm {summary(ts['pdm'])['median']:.3f} s, closed form {summary(ts['closed_form'])['median']:.4f} s "
              f"(medians); max rel. difference from pdm's t_quarter {err_cf:.1e}")  # fmt: skip
        print(_ratio_line("pdm / NumPy closed form (target <= 25x)", r))
        out.update(
            closed_form_n=nbig,
            pdm_s=summary(ts["pdm"]),
            numpy_closed_form_s=summary(ts["closed_form"]),
            ratio_to_closed_form=r["median"],
            ratio_to_closed_form_spread=r,
        )
        met["closed_form"] = r["median"] <= targets["ratio_to_closed_form_max"]

    if "jacobian" in only:
        nj = args.jac_n
        print(f"\n== full Jacobian of all metrics w.r.t. {len(PATHS)} continuous parameters (N={nj:,d}) ==")
        if nj < JAC_MIN_ROWS:
            print(f"(N below the stated minimum size {JAC_MIN_ROWS:,d}: the ratio is not a measurement)")
        v = design(nj, seed=3)
        b, axes = pdm.batch(base, v)
        names = ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin")

        def vec(q):
            m = pdm.metrics(q, "rolling")
            return jnp.stack([getattr(m, k) for k in names])

        def jac_row(q):
            # d(8 metrics) / d(the 12 physical parameters): the tangents seed those 12 leaves only (jacfwd of the
            # whole Params pytree would also push tangents for the 14 twin/penalty settings the model never reads)
            x0 = jnp.stack([jnp.asarray(pdm.get(q, k), dtype=float) for k in PATHS])
            return jax.jacfwd(lambda x: vec(pdm.replace(q, dict(zip(PATHS, x)))))(x0)

        fwd = jax.jit(jax.vmap(vec, in_axes=(axes,)))
        jac = jax.jit(jax.vmap(jac_row, in_axes=(axes,)))
        # the same-run baseline of the derivative rules: plain AD through the quadrature, the roots and the friction
        # search (what the Jacobian was before issue 30), traced under the switch
        with plain_ad():
            jac_ad = jax.jit(jax.vmap(jac_row, in_axes=(axes,))).lower(b).compile()
        # The user's path: pdm.evaluate and pdm.jacobian through the batch engine (chunks, cache-sized blocks, masks).
        ev = lambda: pdm.evaluate(b, axes, "rolling")  # noqa: E731
        jf = lambda: pdm.jacobian(b, axes, "rolling", outputs=names, wrt=PATHS)["jacobian"]  # noqa: E731
        ts = interleaved({"bare_fwd": lambda: fwd(b), "bare_jac": lambda: jac(b), "bare_jac_plain_ad": lambda: jac_ad(b),
                          "evaluate": ev, "jacobian": jf}, args.rounds)  # fmt: skip
        J = np.asarray(jf())
        assert J.shape == (nj, len(names), len(PATHS)) and np.isfinite(J).all()
        rb = paired_ratio(ts["bare_jac"], ts["bare_fwd"])
        ru = paired_ratio(ts["jacobian"], ts["evaluate"])
        ra = paired_ratio(ts["bare_jac_plain_ad"], ts["bare_fwd"])
        J_ad = np.asarray(jac_ad(b))
        rule_err = float(
            np.max(np.abs(J_ad - np.asarray(jac(b))) / np.maximum(np.abs(J_ad).max(axis=2, keepdims=True), 1e-300))
        )
        print(f"bare jit(vmap): forward {summary(ts['bare_fwd'])['median']:.3f} s, "
              f"jacfwd {summary(ts['bare_jac'])['median']:.3f} s (medians)")  # fmt: skip
        print(_ratio_line("bare jacfwd / forward", rb))
        print(_ratio_line("the same with plain AD (no derivative rules: the baseline)", ra))
        print(f"derivative rules vs plain AD: max |difference| {rule_err:.1e} of each row's largest derivative")
        print(f"pdm.evaluate {summary(ts['evaluate'])['median']:.3f} s, pdm.jacobian {summary(ts['jacobian'])['median']:.3f} s"
              " (medians)")  # fmt: skip
        print(_ratio_line("pdm.jacobian / pdm.evaluate (target <= 2x)", ru))
        out.update(
            jac_n=nj,
            jac_below_minimum_size=nj < JAC_MIN_ROWS,
            jac_min_rows=JAC_MIN_ROWS,
            jacobian_s=summary(ts["jacobian"])["median"],
            forward_s=summary(ts["evaluate"])["median"],
            jacobian_over_forward=ru["median"],
            jacobian_over_forward_spread=ru,
            times_s={k: summary(x) for k, x in ts.items()},
            bare_jit_vmap={
                "forward_s": summary(ts["bare_fwd"])["median"],
                "jacobian_s": summary(ts["bare_jac"])["median"],
                "ratio": rb["median"],
                "spread": rb,
                "plain_ad_jacobian_s": summary(ts["bare_jac_plain_ad"])["median"],
                "plain_ad_ratio": ra["median"],
                "plain_ad_spread": ra,
                "rules_vs_plain_ad_max_rel": rule_err,
            },
        )
        met["jacobian"] = ru["median"] <= targets["jacobian_over_forward_max"]
    if args.json:
        out.update(targets=targets, met=met)
        print(json.dumps(out))


if __name__ == "__main__":
    main()

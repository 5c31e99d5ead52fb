"""Throughput of the exact rolling model: combinations/s for all metrics in float64, against two baselines
computed in the same run, and the cost of the full Jacobian relative to one forward evaluation.

Baselines (same physics, same metrics: t_quarter, R_max over the duration, a0, mu_required_max):
* SciPy: a Python loop of ``solve_ivp`` (DOP853, events at theta = pi/2 and at the turning point) per
  combination, tolerances tightened until t_quarter is within rtol 1e-6 of the exact value;
* NumPy: the whole batch stepped at once with RK4 on a fixed grid, dt chosen for rtol 1e-6 on t_quarter.

* NumPy closed form: the undamped pendulum's t_quarter = sqrt(J / 2G) int_0^{pi/2} sin^{-1/2} (the exact value
  without rolling resistance), vectorised over the whole batch, geometry included: the floor of what any
  evaluation of this design space costs.

Usage: python benchmarks/rolling_throughput.py [--sizes 1000 10000 100000 1000000] [--scipy-n 200] [--json]
Targets (issue 13, 2 cores): 1e6 combinations <= 25x the NumPy closed form; >= 2000x the SciPy loop;
Jacobian <= 2x forward (median of 5 runs). ``--json`` prints one JSON object (times, ratios, targets, machine)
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
from scipy.integrate import solve_ivp  # noqa: E402

import pdm  # noqa: E402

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
def timed_median(fn, repeat=5):
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        jax.block_until_ready(out)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def timed(fn, repeat=3):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        jax.block_until_ready(out)
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--scipy-n", type=int, default=200)
    ap.add_argument("--numpy-n", type=int, default=10_000)
    ap.add_argument("--jac-n", type=int, default=32768)  # a multiple of the engine's blocks
    ap.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = ap.parse_args()
    print(f"machine: {describe(machine())}")
    base = pdm.load_config(os.path.join(os.path.dirname(__file__), "..", "configs", "paper_basic.yaml"))
    T = float(base.simulation.duration)

    print("\n== pdm rolling model, all metrics, float64 ==")
    rates = {}
    for n in args.sizes:
        b, axes = pdm.batch(base, design(n))
        t_compile0 = time.perf_counter()
        jax.block_until_ready(pdm.evaluate(b, axes, "rolling"))
        first = time.perf_counter() - t_compile0
        best, _ = timed(lambda b=b, axes=axes: pdm.evaluate(b, axes, "rolling"))
        rates[n] = n / best
        print(f"N={n:>9,d}  first call {first:7.3f} s  steady {best:7.3f} s  {n / best:12,.0f} combinations/s")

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

    nbig = max(args.sizes)
    v = design(nbig)
    t_cf, tq_cf = timed(lambda: numpy_closed_form(v))
    k = min(nbig, 10_000)  # the first k combinations of the same design (design(k) would draw other values)
    b, axes = pdm.batch(base, {name: x[:k] for name, x in v.items()})
    err_cf = np.max(np.abs(tq_cf[:k] / np.asarray(pdm.evaluate(b, axes, "rolling").t_quarter) - 1))
    print(f"\n== vectorised NumPy closed-form pendulum t_quarter (N={nbig:,d}) ==")
    print(f"{t_cf:.4f} s, max rel. difference from pdm's t_quarter {err_cf:.1e}")

    t_pdm = nbig / rates[nbig]
    print("\n== ratios ==")
    print(f"pdm at N={nbig:,d}: {t_pdm:.3f} s for {nbig:,d} combinations")
    print(f"pdm / NumPy closed form: {t_pdm / t_cf:8.1f}x the time (target <= 25x)")
    print(f"pdm / SciPy loop : {rates[nbig] / scipy_rate:10,.0f}x (target >= 2000x)")
    print(f"pdm / NumPy RK4  : {rates[nbig] / numpy_rate:10,.1f}x")

    print(f"\n== full Jacobian of all metrics w.r.t. {len(PATHS)} continuous parameters (N={args.jac_n:,d}) ==")
    nj = args.jac_n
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
    jax.block_until_ready(fwd(b))
    jax.block_until_ready(jac(b))
    tf_raw, _ = timed_median(lambda: fwd(b))
    tj_raw, J = timed_median(lambda: jac(b))
    assert J.shape == (nj, len(names), len(PATHS)) and np.isfinite(np.asarray(J)).all()
    print(f"bare jit(vmap): forward {tf_raw:.3f} s, jacfwd {tj_raw:.3f} s (medians of 5): {tj_raw / tf_raw:.2f}x")
    # The user's path: pdm.evaluate and pdm.jacobian through the batch engine (chunks, cache-sized blocks, masks).
    ev = lambda: pdm.evaluate(b, axes, "rolling")  # noqa: E731
    jf = lambda: pdm.jacobian(b, axes, "rolling", outputs=names, wrt=PATHS)["jacobian"]  # noqa: E731
    jax.block_until_ready(ev())
    jax.block_until_ready(jf())
    tf, _ = timed_median(ev)
    tj, J = timed_median(jf)
    assert np.isfinite(np.asarray(J)).all()
    print(f"pdm.evaluate {tf:.3f} s, pdm.jacobian {tj:.3f} s (medians of 5): Jacobian / forward = {tj / tf:.2f}x"
          " (target <= 2x)")  # fmt: skip
    if args.json:
        out = {
            "script": "rolling_throughput",
            "machine": machine(),
            "steady_s": {str(n): n / r for n, r in rates.items()},
            "combinations_per_s": {str(n): r for n, r in rates.items()},
            "numpy_closed_form_s": t_cf,
            "scipy_rate": scipy_rate,
            "numpy_rk4_rate": numpy_rate,
            "ratio_to_closed_form": t_pdm / t_cf,
            "ratio_vs_scipy": rates[nbig] / scipy_rate,
            "ratio_vs_numpy_rk4": rates[nbig] / numpy_rate,
            "jacobian_s": tj,
            "forward_s": tf,
            "jacobian_over_forward": tj / tf,
            "bare_jit_vmap": {"forward_s": tf_raw, "jacobian_s": tj_raw, "ratio": tj_raw / tf_raw},
            "targets": {"ratio_to_closed_form_max": 25, "ratio_vs_scipy_min": 2000, "jacobian_over_forward_max": 2},
            "met": {
                "closed_form": t_pdm / t_cf <= 25,
                "scipy": rates[nbig] / scipy_rate >= 2000,
                "jacobian": tj / tf <= 2,
            },
        }
        print(json.dumps(out))


if __name__ == "__main__":
    main()

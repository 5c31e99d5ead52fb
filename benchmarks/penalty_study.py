"""The ADAMS-style penalty model against the paper's Tables 1-3 (MSC.ADAMS), its calibration, step convergence,
the mass-dependence test, the experiment's drift, and throughput.

    python benchmarks/penalty_study.py [--json] [--skip-throughput] [--substeps N]

Calibration: on Table 1 only (R_max of all five rows, t_pi/2 of the four rows other than 2.7 deg, whose t_pi/2
breaks the t ~ 1/sqrt(sin beta) scaling every other row follows; shown, not fitted), residuals scaled by the
goals (3 mm, 1 %), least squares (scipy) with exact forward-mode Jacobians. Free: the stiction velocity v_s
(friction_velocity kept at 10 v_s, ADAMS's default ratio); all other settings are ADAMS's defaults (a fit with
the stiffness free too is reported: the stiffness does not move the metrics). Then Tables 2-3 are predicted at
1.8 deg without refitting. Prints tables; the last line with --json is one JSON object of every number.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402
from scipy.optimize import brentq, least_squares  # noqa: E402

from pdm.core.params import batch, replace  # noqa: E402
from pdm.core.units import parse_quantity  # noqa: E402
from pdm.io.config import load_config  # noqa: E402
from pdm.models import batch as _models  # noqa: E402
from pdm.models import penalty as _penalty  # noqa: E402

DEG = math.pi / 180
GOAL_R, GOAL_T = 3e-3, 0.01  # m, relative


def read_csv(name):
    with open(ROOT / "sweeps" / name) as fh:
        return list(csv.DictReader(fh))


def tables(base):
    """(name, rows) with rows: list of (label, {path: SI value}, ADAMS {R_max, d_max, t_quarter} SI)."""
    mats = yaml.safe_load(open(ROOT / "configs" / "materials.yaml"))
    t1 = [
        (
            f"{r['platform.slope [deg]']} deg",
            {"platform.slope": float(r["platform.slope [deg]"]) * DEG},
            {
                k: float(r[f"{k} [{u}]"]) * f
                for k, u, f in (("R_max", "mm", 1e-3), ("d_max", "mm", 1e-3), ("t_quarter", "s", 1))
            },
        )
        for r in read_csv("table1_slope.csv")
    ]
    t2 = []
    for r in read_csv("table2_material.csv"):
        m = mats[r["object.material"]]
        vals = {
            "platform.slope": 1.8 * DEG,
            "object.density": parse_quantity(m["density"], "density", "density"),
            "contact.mu_static": float(m["mu_static"]),
            "contact.mu_dynamic": float(m["mu_dynamic"]),
        }
        ref = {
            k: float(r[f"{k} [{u}]"]) * f
            for k, u, f in (("R_max", "mm", 1e-3), ("d_max", "mm", 1e-3), ("t_quarter", "s", 1))
        }
        t2.append((r["object.material"], vals, ref))
    t3 = [
        (
            f"r_ws {r['object.r_small [mm]']} mm",
            {"platform.slope": 1.8 * DEG, "object.r_small": float(r["object.r_small [mm]"]) * 1e-3},
            {
                k: float(r[f"{k} [{u}]"]) * f
                for k, u, f in (("R_max", "mm", 1e-3), ("d_max", "mm", 1e-3), ("t_quarter", "s", 1))
            },
        )
        for r in read_csv("table3_small_radius.csv")
    ]
    return [("Table 1 (slope)", t1), ("Table 2 (material, at 1.8 deg)", t2), ("Table 3 (r_ws, at 1.8 deg)", t3)]


ROW_KEYS = ("platform.slope", "object.density", "contact.mu_static", "contact.mu_dynamic", "object.r_small")


def row_matrix(base, rows):
    return np.array([[v.get(k, float(_get(base, k))) for k in ROW_KEYS] for _, v, _ in rows])


def _get(p, path):
    sec, name = path.split(".")
    return getattr(getattr(p, sec), name)


def make_eval(base):
    """f(rows (N, 5), theta) -> (R_max, d_max, t_quarter, lateral creep small, peak slip small) (N,) each, where
    theta = (log v_s, log k) and v_d = 10 v_s."""

    def one(row, theta):
        vs, k = jnp.exp(theta[0]), jnp.exp(theta[1])
        upd = dict(zip(ROW_KEYS, row))
        upd.update({"penalty.stiction_velocity": vs, "penalty.friction_velocity": 10 * vs, "penalty.stiffness": k})
        r = _penalty.run(replace(base, upd))
        m = r.metrics
        return jnp.stack([m.R_max, m.d_max, m.t_quarter, r.creep.lateral_small, r.creep.peak_slip_small, m.status])

    f = jax.jit(jax.vmap(one, in_axes=(0, None)))
    jac = jax.jit(jax.vmap(jax.jacfwd(one, argnums=1), in_axes=(0, None)))
    return f, jac


THETA_DEFAULT = (math.log(0.1), math.log(1e5))  # ADAMS: v_s 100 mm/s, stiffness 1e5 N/mm^2.2


def calibrate(f, jac, rows1, ref1, free=(0,), theta0=THETA_DEFAULT, bounds=None):
    """Least squares on Table 1 (R_max all rows, t_pi/2 except 2.7 deg). ``free``: indices of theta fitted."""
    theta0 = np.array(theta0, dtype=float)
    keep_t = np.array([abs(s - 2.7 * DEG) > 1e-9 for s in rows1[:, 0]])
    R_ref = np.array([r["R_max"] for r in ref1])
    t_ref = np.array([r["t_quarter"] for r in ref1])

    def full(x):
        th = theta0.copy()
        th[list(free)] = x
        return th

    def res(x):
        out = np.asarray(f(rows1, jnp.asarray(full(x))))
        return np.concatenate([(out[:, 0] - R_ref) / GOAL_R, ((out[:, 2] / t_ref - 1) / GOAL_T)[keep_t]])

    def jres(x):
        J = np.asarray(jac(rows1, jnp.asarray(full(x))))[:, :, list(free)]  # (N, 5, nfree)
        return np.concatenate([J[:, 0, :] / GOAL_R, (J[:, 2, :] / t_ref[:, None] / GOAL_T)[keep_t]])

    t0 = time.perf_counter()
    if bounds is None:
        sol = least_squares(res, theta0[list(free)], jac=jres, method="lm", xtol=1e-10)
    else:
        sol = least_squares(res, theta0[list(free)], jac=jres, method="trf", bounds=bounds, xtol=1e-10)
    return full(sol.x), sol, time.perf_counter() - t0


def compare_rows(name, rows, vals, rigid):
    out = []
    for (label, _, ref), v, rg in zip(rows, vals, rigid):
        out.append(
            {
                "table": name,
                "row": label,
                "adams": {k: ref[k] for k in ("R_max", "d_max", "t_quarter")},
                "penalty": {"R_max": float(v[0]), "d_max": float(v[1]), "t_quarter": float(v[2])},
                "rigid": {"R_max": float(rg[0]), "d_max": float(rg[1]), "t_quarter": float(rg[2])},
                "creep_small": float(v[3]),
                "peak_slip_small": float(v[4]),
                "err_R_mm": (float(v[0]) - ref["R_max"]) * 1e3,
                "err_d_mm": (float(v[1]) - ref["d_max"]) * 1e3,
                "err_t_pct": (float(v[2]) / ref["t_quarter"] - 1) * 100,
                "rigid_err_R_mm": (float(rg[0]) - ref["R_max"]) * 1e3,
                "rigid_err_t_pct": (float(rg[2]) / ref["t_quarter"] - 1) * 100,
            }
        )
    return out


def rigid_metrics(base, rows):
    M = row_matrix(base, rows)
    b, ax = batch(base, {k: M[:, i] for i, k in enumerate(ROW_KEYS)})
    m = _models.evaluate(b, ax, "rolling")
    return np.stack([np.asarray(m.R_max), np.asarray(m.d_max), np.asarray(m.t_quarter)], 1)


def print_table(rows):
    print(
        f"{'row':<22} {'R_max ADAMS/pen/rigid [mm]':>30} {'err':>7} {'d_max err':>9} {'t ADAMS/pen/rigid [s]':>24} {'err %':>7} {'creep mm':>8}"
    )
    for r in rows:
        a, p, g = r["adams"], r["penalty"], r["rigid"]
        print(
            f"{r['row']:<22} {a['R_max'] * 1e3:9.2f} {p['R_max'] * 1e3:9.2f} {g['R_max'] * 1e3:9.2f} {r['err_R_mm']:+7.2f}"
            f" {r['err_d_mm']:+9.2f} {a['t_quarter']:7.3f} {p['t_quarter']:7.3f} {g['t_quarter']:7.3f} {r['err_t_pct']:+7.2f}"
            f" {r['creep_small'] * 1e3:8.2f}"
        )


def worst(rows, exclude_t=()):
    def mx(key, rs):
        rs = list(rs)
        i = int(np.argmax([abs(r[key]) for r in rs]))
        return {"value": rs[i][key], "row": rs[i]["row"]}

    return {
        "R_max_mm": mx("err_R_mm", rows),
        "d_max_mm": mx("err_d_mm", rows),
        "t_quarter_pct": mx("err_t_pct", [r for r in rows if r["row"] not in exclude_t]),
    }


def convergence(base, theta, rows, subs=(5, 10, 20, 40, 80)):
    out = []
    M = row_matrix(base, rows)
    for s in subs:
        f, _ = make_eval(replace(base, {"penalty.substeps": s}))
        v = np.asarray(f(M, jnp.asarray(theta)))
        out.append((s, v[:, 0], v[:, 2]))
    ref_R, ref_t = out[-1][1], out[-1][2]
    res = []
    for s, R, t in out:
        dt = float(base.simulation.duration) / ((base.simulation.n_frames - 1) * s)
        res.append(
            {
                "substeps": s,
                "dt_ms": dt * 1e3,
                "max_dR_mm": float(np.max(np.abs(R - ref_R)) * 1e3),
                "max_dt_rel": float(np.max(np.abs(t / ref_t - 1))),
            }
        )
    return res


def throughput(base, theta, n=1000, repeats=2):
    rng = np.random.default_rng(0)
    slopes = rng.uniform(0.9, 4.5, n) * DEG
    q = replace(
        base,
        {
            "penalty.stiction_velocity": float(np.exp(theta[0])),
            "penalty.friction_velocity": float(10 * np.exp(theta[0])),
            "penalty.stiffness": float(np.exp(theta[1])),
        },
    )
    b, ax = batch(q, {"platform.slope": slopes})
    t0 = time.perf_counter()
    m = _models.evaluate(b, ax, "penalty")
    np.asarray(m.R_max)
    first = time.perf_counter() - t0
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        m = _models.evaluate(b, ax, "penalty")
        np.asarray(m.R_max)
        best = min(best, time.perf_counter() - t0)
    steps = (base.simulation.n_frames - 1) * base.penalty.substeps
    return {
        "rows": n,
        "duration_s": float(base.simulation.duration),
        "steps_per_row": steps,
        "first_call_s": first,
        "steady_s": best,
        "rows_per_s": n / best,
        "env_steps_per_s": n * steps / best,
        "devices": len(jax.local_devices()),
        "all_ok": bool(np.all(np.asarray(m.status) == 0)),
        "load_avg": os.getloadavg()[0],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument("--substeps", type=int, default=None, help="RK4 steps per 10 ms frame (default: penalty.substeps)")
    args = ap.parse_args(argv)
    base = load_config(str(ROOT / "configs" / "paper_basic.yaml"), [])
    if args.substeps:
        base = replace(base, {"penalty.substeps": args.substeps})
    result = {"substeps": base.penalty.substeps}
    tabs = tables(base)
    f, jac = make_eval(base)
    (_, rows1), *_ = tabs
    M1 = row_matrix(base, rows1)
    ref1 = [r for _, _, r in rows1]

    # evidence on Table 1's 2.7 deg row: t_pi/2 sqrt(sin beta) is constant for a pendulum-like rolling motion
    scal = [r["t_quarter"] * math.sqrt(math.sin(v["platform.slope"])) for _, v, r in rows1]
    result["t_sqrt_sin"] = scal
    print(
        "Table 1: t_pi/2 * sqrt(sin beta) [s] (constant under t ~ 1/sqrt(sin beta)):",
        " ".join(f"{x:.4f}" for x in scal),
    )

    theta_def = np.array([math.log(0.1), math.log(1e5)])
    theta, sol, tfit = calibrate(f, jac, M1, ref1)
    # stiffness free too, within 1e3..1e6 N/mm^2.2 (stiffer needs more substeps on the light objects)
    theta2, sol2, _ = calibrate(
        f, jac, M1, ref1, free=(0, 1), bounds=([math.log(1e-3), math.log(1e3)], [math.log(1.0), math.log(1e6)])
    )
    vs, k = float(np.exp(theta[0])), float(np.exp(theta[1]))
    result["calibration"] = {
        "free": "penalty.stiction_velocity (friction_velocity = 10 v_s)",
        "stiction_velocity_m_s": vs,
        "friction_velocity_m_s": 10 * vs,
        "stiffness_N_at_1mm": k,
        "cost": float(sol.cost),
        "fit_seconds": tfit,
        "nfev": int(sol.nfev),
        "with_stiffness_free": {
            "stiction_velocity_m_s": float(np.exp(theta2[0])),
            "stiffness_N_at_1mm": float(np.exp(theta2[1])),
            "cost": float(sol2.cost),
        },
    }
    print(
        f"\nCalibrated on Table 1: v_s = {vs * 1e3:.2f} mm/s, v_d = {10 * vs * 1e3:.1f} mm/s (stiffness {k:.3g} N/mm^2.2, ADAMS defaults otherwise); "
        f"cost {sol.cost:.3f}, {tfit:.1f} s. With the stiffness free too: v_s = {np.exp(theta2[0]) * 1e3:.2f} mm/s, "
        f"k = {np.exp(theta2[1]):.3g}, cost {sol2.cost:.3f}"
    )

    result["tables"] = {}
    for name, rows in tabs:
        M = row_matrix(base, rows)
        vals = np.asarray(f(M, jnp.asarray(theta)))
        vals_def = np.asarray(f(M, jnp.asarray(theta_def)))
        cmp_rows = compare_rows(name, rows, vals, rigid_metrics(base, rows))
        excl = ("2.7 deg",) if name.startswith("Table 1") else ()
        w = worst(cmp_rows, excl)
        w_def = worst(compare_rows(name, rows, vals_def, rigid_metrics(base, rows)), excl)
        w_rigid = {
            "R_max_mm": max((r["rigid_err_R_mm"] for r in cmp_rows), key=abs),
            "t_quarter_pct": max((r["rigid_err_t_pct"] for r in cmp_rows if r["row"] not in excl), key=abs),
        }
        result["tables"][name] = {"rows": cmp_rows, "worst": w, "worst_adams_defaults": w_def, "worst_rigid": w_rigid}
        print(f"\n{name}{' -- calibration table' if name.startswith('Table 1') else ' -- predicted, no refit'}")
        print_table(cmp_rows)
        print(
            f"worst: R_max {w['R_max_mm']['value']:+.2f} mm ({w['R_max_mm']['row']}), d_max {w['d_max_mm']['value']:+.2f} mm "
            f"({w['d_max_mm']['row']}), t_pi/2 {w['t_quarter_pct']['value']:+.2f} % ({w['t_quarter_pct']['row']})"
            + (" [2.7 deg t_pi/2 excluded]" if excl else "")
            + f"; rigid rolling: R_max {w_rigid['R_max_mm']:+.2f} mm, t_pi/2 {w_rigid['t_quarter_pct']:+.2f} %"
        )

    # Diagnostic (not the prediction): every Table 2-3 row ran at 1.8 deg, and Table 1's 1.8 deg row creeps far less
    # than its neighbours. Fit v_s to that one R_max and see whether Tables 2-3 are consistent with it.
    i18 = next(i for i, (_, v, _) in enumerate(rows1) if abs(v["platform.slope"] - 1.8 * DEG) < 1e-9)

    def r18(x):
        return [
            (float(np.asarray(f(M1[i18 : i18 + 1], jnp.asarray([x[0], theta[1]])))[0, 0]) - ref1[i18]["R_max"]) / GOAL_R
        ]

    lv18 = least_squares(r18, [theta[0]], xtol=1e-8).x[0]
    th18 = np.array([lv18, theta[1]])
    diag = {"stiction_velocity_m_s": float(np.exp(lv18)), "tables": {}}
    print(
        f"\nDiagnostic: v_s fitted to Table 1's 1.8 deg R_max alone = {np.exp(lv18) * 1e3:.1f} mm/s; Tables 2-3 with it:"
    )
    for name, rows in tabs[1:]:
        cmp18 = compare_rows(
            name, rows, np.asarray(f(row_matrix(base, rows), jnp.asarray(th18))), rigid_metrics(base, rows)
        )
        w18 = worst(cmp18)
        diag["tables"][name] = {"rows": cmp18, "worst": w18}
        print(
            f"  {name}: "
            + ", ".join(f"{r['row']} {r['err_R_mm']:+.2f} mm" for r in cmp18)
            + f"; worst d_max {w18['d_max_mm']['value']:+.2f} mm, t_pi/2 {w18['t_quarter_pct']['value']:+.2f} %"
        )
    result["diagnostic_1p8deg"] = diag

    # mass dependence: wood vs steel at 1.8 deg, same contact (stiffness fixed in N/mm^e), stiffness scanned
    steel = {"platform.slope": 1.8 * DEG, "object.density": 7975.0}
    wood = {"platform.slope": 1.8 * DEG, "object.density": 438.7}
    ks = [1e3, 1e4, 1e5, 1e6, 1e7]
    mass = []
    for kk in ks:
        th = np.array([theta[0], math.log(kk)])
        Mw = np.array([[v.get(key, float(_get(base, key))) for key in ROW_KEYS] for v in (steel, wood)])
        out = np.asarray(f(Mw, jnp.asarray(th)))
        ok = bool(np.all(out[:, 5] != 3))  # status 3 (failed): a step beyond RK4's stability limit
        mass.append(
            {
                "stiffness": kk,
                "status_ok": ok,
                "status": [int(out[0, 5]), int(out[1, 5])],  # 1 "slips": a wheel's load touched 0 (soft contact)
                "steel_R_max_mm": out[0, 0] * 1e3 if ok else None,
                "wood_R_max_mm": out[1, 0] * 1e3 if ok else None,
                "wood_minus_steel_mm": (out[1, 0] - out[0, 0]) * 1e3 if ok else None,
            }
        )
    result["mass_dependence"] = mass
    print("\nMass dependence at 1.8 deg (same contact for both; ADAMS: wood - steel = +9.3 mm):")
    for r in mass:
        if not r["status_ok"]:
            print(
                f"  k = {r['stiffness']:.0e} N/mm^2.2: failed (wood: step beyond RK4's stability limit, needs more substeps)"
            )
            continue
        print(
            f"  k = {r['stiffness']:.0e} N/mm^2.2: steel {r['steel_R_max_mm']:.2f}  wood {r['wood_R_max_mm']:.2f}"
            f"  wood - steel {r['wood_minus_steel_mm']:+.3f} mm"
            + ("" if r["status"] == [0, 0] else f"  (status steel/wood {r['status']}: 1 = a wheel's load touched 0)")
        )

    # the experiment: which v_s makes d_rel = 5.8 % at 2.7 deg (steel, mu_s 0.6)?
    row27 = np.array([[2.7 * DEG, 7975.0, 0.6, 0.4, 0.030]])

    def drel(lvs):
        return float(np.asarray(f(row27, jnp.asarray([lvs, theta[1]])))[0, 1]) / 0.852 - 0.058

    lvs = brentq(drel, math.log(0.01), math.log(1.0), xtol=1e-6)
    out27 = np.asarray(f(row27, jnp.asarray([lvs, theta[1]])))[0]
    result["experiment"] = {
        "stiction_velocity_m_s": float(np.exp(lvs)),
        "R_max_mm": out27[0] * 1e3,
        "creep_small_mm": out27[3] * 1e3,
        "peak_slip_mm_s": out27[4] * 1e3,
    }
    print(
        f"\nExperiment (d_rel 5.8 % at 2.7 deg): v_s = {np.exp(lvs) * 1e3:.1f} mm/s; lateral creep {out27[3] * 1e3:.1f} mm, peak slip {out27[4] * 1e3:.1f} mm/s"
    )

    # step convergence at the calibrated parameters (Table 1 rows)
    conv = convergence(base, theta, rows1)
    result["convergence"] = conv
    print("\nStep convergence (Table 1 rows, vs 80 substeps = 0.125 ms):")
    for c in conv:
        print(
            f"  substeps {c['substeps']:3d} (dt {c['dt_ms']:.3f} ms): max |dR_max| {c['max_dR_mm']:.2e} mm, max |dt/t| {c['max_dt_rel']:.2e}"
        )

    if not args.skip_throughput:
        tp = throughput(base, theta)
        result["throughput"] = tp
        print(
            f"\nThroughput: {tp['rows']} rows x {tp['duration_s']:g} s ({tp['steps_per_row']} RK4 steps each) on {tp['devices']} XLA host devices: "
            f"first call {tp['first_call_s']:.1f} s, steady {tp['steady_s']:.1f} s = {tp['rows_per_s']:.1f} rows/s, "
            f"{tp['env_steps_per_s'] / 1e3:.0f}k env-steps/s (load avg {tp['load_avg']:.1f})"
        )
    if args.json:
        print(json.dumps(result, default=float))


if __name__ == "__main__":
    main()

"""The exact rolling model against an independent brute-force rigid-body integration (tests/reference_rigid.py),
conservation of energy and its own closed forms.

Tolerances: the reference integrates the full 6-DOF Newton-Euler equations with no-slip constraints by DOP853 at
rtol 1e-10 (energy drift ~1e-14 J, constraint error ~1e-13), so agreement to 1e-7 relative (times, headings) and
1e-6 N (forces) is far above both methods' own errors and far below any modelling difference.
"""

import math

import jax
import numpy as np
import pytest
from conftest import CONFIGS
from reference_rigid import simulate_reference, t_quarter_reference
from scipy.optimize import minimize_scalar

import pdm
from pdm.core import motion as _motion
from pdm.models import rolling as _rolling


def _ref_args(p):
    o = p.object
    return dict(
        r_small=float(o.r_small),
        r_big=float(o.r_big),
        width=float(o.wheel_width),
        axle_length=float(o.axle_length),
        density=float(o.density),
        slope=float(p.platform.slope),
        axle_mass=float(o.axle_mass),
        axle_radius=float(o.axle_radius),
    )


CASES = {
    "basic 2.7 deg": {},
    "4.5 deg": {"platform.slope": math.radians(4.5)},
    "r_small 27.167 mm": {"object.r_small": 0.027167},
    "wide, short, heavy axle, 6 deg": {
        "object.wheel_width": 0.05,
        "object.axle_length": 0.12,
        "object.axle_mass": 0.3,
        "object.axle_radius": 0.004,
        "platform.slope": math.radians(6.0),
    },
}


@pytest.mark.parametrize("case", [pytest.param(c, marks=[pytest.mark.slow] if i else []) for i, c in enumerate(CASES)])
def test_t_quarter_matches_reference(basic, case):
    p = pdm.replace(basic, CASES[case])
    ref = t_quarter_reference(**_ref_args(p))
    assert float(pdm.metrics(p, "rolling").t_quarter) == pytest.approx(ref, rel=1e-7)


@pytest.fixture(scope="module")
def reference_run(basic):
    return simulate_reference(**_ref_args(basic), t_end=6.0, n_out=61)


@pytest.mark.slow
def test_trajectory_and_forces_match_reference(basic, reference_run):
    ref = reference_run
    p = pdm.replace(basic, {})
    heading, xyz = pdm.state_at(p, ref["t"])
    np.testing.assert_allclose(np.asarray(heading), ref["heading"], atol=1e-8)
    np.testing.assert_allclose(np.asarray(xyz), ref["small_center"], atol=1e-8)
    # R_max over 6 s: the distance from P of the reference's small centre, against the exact metric.
    d = np.hypot(ref["small_center"][:, 0] + 0.852, ref["small_center"][:, 1])
    assert float(pdm.metrics(p).R_max) == pytest.approx(d.max(), abs=1e-8)
    # Contact forces along the reference's motion (normal and rolling-direction friction per wheel, lateral sum).
    d_ = _rolling.dynamics(p)
    thd = np.sqrt(np.maximum(np.asarray(jax.vmap(d_.w)(heading)), 0))
    thd = np.where(ref["t"] > ref["t"][np.argmax(heading)], -thd, thd)
    cf = jax.vmap(lambda th, w: _rolling.contact_forces(d_, th, w, d_.accel(th, w)))(heading, thd)
    first = ref["t"] <= 6.0
    np.testing.assert_allclose(np.asarray(cf.N_s)[first], ref["N_small"][first], atol=1e-6)
    np.testing.assert_allclose(np.asarray(cf.N_b)[first], ref["N_big"][first], atol=1e-6)
    np.testing.assert_allclose(np.asarray(cf.f2_s)[first], ref["f_roll_small"][first], atol=1e-6)
    np.testing.assert_allclose(np.asarray(cf.f2_b)[first], ref["f_roll_big"][first], atol=1e-6)
    np.testing.assert_allclose(np.asarray(cf.F1)[first], ref["f_lateral_sum"][first], atol=1e-6)


def test_least_friction_split_is_no_worse_than_any_split(basic):
    """The reported per-wheel requirement is the minimum over lateral splits: the reference's equal split needs
    at least as much, and no split of a fine scan needs less."""
    p = basic
    d = _rolling.dynamics(p)
    for th in np.linspace(0.0, math.pi / 2, 7):
        w = d.w(th)
        cf = _rolling.contact_forces(d, th, np.sqrt(w), d.accel(th, 0.0, w))
        a, c, F1, Ns, Nb = (float(v) for v in (cf.f2_s, cf.f2_b, cf.F1, cf.N_s, cf.N_b))

        def need(x, a=a, c=c, F1=F1, Ns=Ns, Nb=Nb):
            return max(math.hypot(x, a) / Ns, math.hypot(F1 - x, c) / Nb)

        best = minimize_scalar(
            need, bounds=(-3 * abs(F1) - 1, 3 * abs(F1) + 1), method="bounded", options={"xatol": 1e-12}
        )
        assert float(cf.mu) == pytest.approx(best.fun, rel=1e-8, abs=1e-12)
        for x in np.linspace(-2, 2, 41) * (abs(F1) + 0.1):
            assert float(cf.mu) <= need(x) + 1e-12


def test_energy_is_conserved(basic):
    """Without rolling resistance the time-stepped motion (RK4) conserves T + V to 1e-12 of the energy scale."""
    tr = pdm.simulate(basic, "rolling")
    scale = float(pdm.tilted_geometry(basic.object).M) * 9.80665 * 1.0 * math.sin(0.047)
    assert np.ptp(np.asarray(tr.energy)) < 1e-12 * scale


def test_rolling_resistance_dissipates(basic):
    p = pdm.replace(basic, {"contact.rolling_resistance": 0.004})
    tr = pdm.simulate(p, "rolling")
    e = np.asarray(tr.energy)
    assert np.all(np.diff(e) <= 1e-12) and e[-1] < -1e-3
    m0, m1 = pdm.metrics(basic), pdm.metrics(p)
    assert float(m1.t_quarter) > float(m0.t_quarter)
    # the exact first-swing solution and the time-stepped one agree on t_quarter (RK4 + linear crossing)
    i = np.argmax(np.asarray(tr.theta) >= math.pi / 2)
    t0, t1 = float(tr.t[i - 1]), float(tr.t[i])
    assert t0 <= float(m1.t_quarter) <= t1


def test_exact_circle_radius_is_R_plus_half_width(basic):
    """The small centre circles the apex at R + (b/2) cos(alpha): eq. (7)'s R is the circle through the
    wheel's mid-plane; the real contact is on the outer rim edge."""
    g = pdm.tilted_geometry(basic.object)
    tr = pdm.simulate(basic, "rolling")
    centre = np.array([-float(g.u_s), 0.0])
    r = np.hypot(*(np.asarray(tr.small_center)[:, :2] - centre).T)
    expected = 0.852 + 0.014 * math.cos(float(g.alpha))
    np.testing.assert_allclose(r, expected, rtol=1e-12)


def test_stalls_when_resistance_exceeds_slope(basic):
    p = pdm.replace(basic, {"contact.rolling_resistance": 0.1})  # 0.1 > tan(2.7 deg) = 0.047
    m = pdm.metrics(p)
    assert int(m.status) == 2 and not np.isfinite(float(m.t_quarter))
    assert "does not start rolling" in pdm.describe_flags(int(m.flags))


def test_low_friction_slips(basic):
    p = pdm.replace(basic, {"contact.mu_static": 0.05, "contact.mu_dynamic": 0.05})
    m = pdm.metrics(p)
    assert bool(m.slips) and int(m.status) == 1 and float(m.slip_margin) < 0


@pytest.mark.parametrize("crr", [0.0, 0.004])
def test_chebyshev_times_match_an_independent_gauss_legendre_quadrature(basic, crr):
    """The swing's Chebyshev time integral (20 nodes) against 48-node Gauss-Legendre on the same de-singularised
    integrand (pdm.core.motion.time_to): both converge exponentially, so they must agree to ~1e-11."""
    p = pdm.replace(basic, {"contact.rolling_resistance": crr, "platform.slope": math.radians(4.5)})
    d = _rolling.dynamics(p)
    th_max = _motion.theta_max(d.w)
    sw = _motion.swing(d.w, th_max)
    for th in (0.3, math.pi / 2, 2.5):
        assert float(sw.time_at_heading(th)) == pytest.approx(float(_motion.time_to(d.w, th)), rel=1e-11)
    assert float(sw.t_turn) == pytest.approx(float(_motion.time_to(d.w, th_max)), rel=1e-10)
    # and the heading at a time inverts the time at a heading
    assert float(sw.heading_at_time(sw.time_at_heading(1.0))) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.slow
def test_friction_maximum_against_a_dense_scan():
    """mu_required_max (13-point grid + parabolic refinement, exact by the envelope theorem where it lands) against
    the maximum of the same required-friction function over 20,001 headings on [0, min(pi/2, theta_max)], over a
    design of 1,000 objects with rolling resistance 0-0.005 (where the maximum can sit between samples, at kinks of
    the least-friction split). Issue 13: this error must not grow; measured worst 2.3e-3 (3,000 rows), median
    2e-4. The model's value is one of the function's values, so it never exceeds the true maximum."""
    import jax.numpy as jnp

    rng = np.random.default_rng(7)
    n = 1000
    base = pdm.load_config(CONFIGS / "paper_basic.yaml")
    b, axes = pdm.batch(
        base,
        {
            "platform.slope": np.radians(rng.uniform(0.5, 5.0, n)),
            "object.r_small": rng.uniform(0.024, 0.034, n),
            "object.r_big": rng.uniform(0.036, 0.040, n),
            "object.wheel_width": rng.uniform(0.015, 0.040, n),
            "object.axle_length": rng.uniform(0.15, 0.30, n),
            "object.density": rng.uniform(400.0, 9000.0, n),
            "contact.rolling_resistance": rng.uniform(0.0, 0.005, n),
        },
    )

    def both(p):
        d = _rolling.dynamics(p)
        quarter = jnp.minimum(0.5 * jnp.pi, jax.lax.stop_gradient(_motion.theta_max(d.w)))
        th = jnp.linspace(0.0, 1.0, 20001) * quarter

        def mu(t):
            w = d.w(t)
            return _rolling.contact_forces(d, t, None, d.accel(t, 0.0, w), w=w).mu

        return jnp.max(jax.vmap(mu)(th)), _rolling.metrics(p).mu_required_max

    dense, got = (np.asarray(a) for a in jax.jit(jax.vmap(both, in_axes=(axes,)))(b))
    ok = np.isfinite(dense)
    assert ok.sum() > 950
    rel = (dense[ok] - got[ok]) / dense[ok]
    assert np.max(np.abs(rel)) < 2.5e-3, np.max(np.abs(rel))
    assert np.median(np.abs(rel)) < 5e-4
    assert np.all(got[ok] <= dense[ok] * (1 + 1e-3))  # never above the function's maximum (beyond the scan's step)

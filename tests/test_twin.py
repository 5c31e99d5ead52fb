"""The MuJoCo contact twin: model build, physics cross-checks against the rolling model, both backends,
forward-mode derivatives.

Cost control (the whole file should take well under 3 minutes on 2 cores): every native simulation of the physics
checks is ONE batched run (module fixture ``native``); every MJX check shares ONE compiled ``evaluate`` (fixture
``mjx``) and one compiled ``jacobian`` (fixture ``jac``), on a 3.5 s horizon (just past t_quarter).
"""

import warnings
from types import SimpleNamespace

import jax
import numpy as np
import pytest

import pdm
from pdm.core.geometry import path_radius, tilted_geometry
from pdm.models import batch as _batch
from pdm.models.twin import mjcf as _mjcf
from pdm.report.snapshots import render_snapshots

TABLE1_SLOPES_DEG = (0.9, 1.8, 2.7, 3.6, 4.5)
TABLE3_R_SMALL_MM = (27.167, 28.136, 30.0, 30.915, 31.847)


# ------------------------------------------------------------------------------------------------------ fixtures
def _rows_to_values(rows, keys):
    return {k: np.array([r[k] for r in rows], dtype=float) for k in keys}


@pytest.fixture(scope="module")
def scenarios(basic):
    """Named rows of the one native batch (6 s, default twin settings)."""
    s0 = float(basic.platform.slope)
    mu_req = float(pdm.metrics(basic, "rolling").mu_required_max)
    base = {
        "platform.slope": s0,
        "object.r_small": float(basic.object.r_small),
        "contact.mu_static": float(basic.contact.mu_static),
        "contact.mu_dynamic": 0.05,  # below every mu_static here: kinetic <= static (a validity rule; unused)
        "twin.solref_timeconst": float(basic.twin.solref_timeconst),
        "object.wheel_width": float(basic.object.wheel_width),
    }
    rows, names = [], {}

    def add(name, **kw):
        names[name] = len(rows)
        rows.append({**base, **{k.replace("__", "."): v for k, v in kw.items()}})

    for deg in TABLE1_SLOPES_DEG:
        add(f"slope_{deg}", platform__slope=np.radians(deg))
    for r in TABLE3_R_SMALL_MM:
        add(f"r_small_{r}", object__r_small=r * 1e-3)
    add("low_friction", contact__mu_static=0.9 * mu_req)  # 10% below the least friction for rolling
    add("enough_friction", contact__mu_static=1.05 * mu_req)  # 5% above it
    add("stiff", twin__solref_timeconst=0.002)  # contact time constant halved: 4x stiffer
    add("thin", object__wheel_width=0.004)  # wheel width 28 -> 4 mm
    add("invalid", object__r_small=0.04)  # r_small > r_big
    return rows, names, mu_req


@pytest.fixture(scope="module")
def native(basic, scenarios):
    """Trajectories, slip and metrics of every scenario on native MuJoCo, and the rolling model's metrics."""
    rows, names, _ = scenarios
    keys = list(rows[0])
    b, ax = pdm.batch(basic, _rows_to_values(rows, keys))
    traj, slip, m = _batch.twin_simulate_batch(b, ax)
    valid = [r for r in rows if r["object.r_small"] < float(basic.object.r_big)]
    rb, rax = pdm.batch(basic, _rows_to_values(valid, keys))
    rolling = jax.tree_util.tree_map(np.asarray, pdm.evaluate(rb, rax, model="rolling"))
    return SimpleNamespace(traj=traj, slip=slip, m=m, rolling=rolling, names=names)


def _row(p, rows, i):
    return pdm.replace(p, rows[i])


# ---------------------------------------------------------------------------------------------- model building
def test_fields_written_into_a_template_equal_a_compiled_model(basic):
    """MJX has no set_const: the fields the twin writes per row (masses, inertias, derived invweight0, bounding
    volumes, sizes, positions, friction, contact parameters, gravity) must equal what the compiler derives."""
    p2 = pdm.replace(
        basic,
        {
            "object.r_small": 0.027,
            "object.wheel_width": 0.02,
            "object.axle_length": 0.19,
            "object.axle_mass": 0.05,
            "platform.slope": 0.06,
            "contact.mu_static": 0.3,
            "contact.mu_dynamic": 0.3,
            "twin.solref_timeconst": 0.003,
            "twin.solimp_dmin": 0.9,
        },
    )
    m2 = _mjcf.compile_model(p2)
    for k, v in _mjcf.model_fields(p2).items():
        ref = getattr(m2.opt, k[4:]) if k.startswith("opt.") else getattr(m2, k)
        np.testing.assert_allclose(np.asarray(v), ref, rtol=1e-12, atol=1e-15, err_msg=k)
    # The object's friction is the one that counts (MuJoCo takes the larger of the two geoms').
    assert m2.geom_friction[_mjcf.GEOM_FLOOR, 0] < m2.geom_friction[_mjcf.GEOM_SMALL, 0] == 0.3
    # Mass and inertia are the parameter set's, set explicitly (not from the geoms' volumes).
    g = tilted_geometry(p2.object)
    assert m2.body_mass[_mjcf.BODY] == pytest.approx(float(g.M), rel=1e-12)
    # At the release both rims touch the surface (zero penetration) and the object is at rest.
    import mujoco

    d = mujoco.MjData(m2)
    d.qpos[:] = np.asarray(_mjcf.initial_qpos(p2))
    mujoco.mj_forward(m2, d)
    dists = sorted(d.contact[i].dist for i in range(d.ncon))
    assert d.ncon == 2 and max(abs(x) for x in dists) < 1e-12


def test_frame_timestep_divides_the_frame_interval(basic):
    dt, spf = _mjcf.frame_timestep(basic)
    assert spf == 20 and dt == pytest.approx(5e-4)
    dt, spf = _mjcf.frame_timestep(pdm.replace(basic, {"twin.timestep": 0.0007}))
    assert dt <= 0.0007 and spf * dt == pytest.approx(0.01)


# ------------------------------------------------------------------------------------------ physics cross-checks
@pytest.mark.parametrize("table", ["slope", "r_small"])
def test_t_quarter_matches_rolling_model_tables_1_and_3(native, table):
    """Tables 1 and 3: with mu 0.6 (5x what rolling needs) and a stiff contact the twin must roll like the
    exact rolling model; measured differences are below 0.07%."""
    m, rolling, names = native.m, native.rolling, native.names
    values = TABLE1_SLOPES_DEG if table == "slope" else TABLE3_R_SMALL_MM
    for v in values:
        i = names[f"{table}_{v}"]
        assert m.status[i] == 0, pdm.describe_flags(m.flags[i])
        assert m.t_quarter[i] == pytest.approx(rolling.t_quarter[i], rel=0.01), (table, v)


def _fit_circle(xy):
    """Least-squares (Kasa) circle through points (n, 2): centre (2,), radius."""
    x, y = xy[:, 0], xy[:, 1]
    a = np.stack([x, y, np.ones_like(x)], 1)
    d, e, f = np.linalg.lstsq(a, -(x**2 + y**2), rcond=None)[0]
    c = np.array([-d / 2, -e / 2])
    return c, np.sqrt(c @ c - f)


@pytest.mark.parametrize("name", ["slope_2.7", "thin"])
def test_start_of_path_is_the_circle_of_eq7_shifted_by_the_wheel_width(basic, scenarios, native, name):
    """Eq. (7)'s R is the radius of zero-width wheels, about P = (-R, 0). A wheel of width b touches the surface
    at its rim edge, b/2 beyond its centre along the axle: the small centre then circles the apex A at
    u_s = R + (b/2) cos(alpha), i.e. the same circle through the start as (7), centre shifted by (b/2) cos(alpha)
    away from the object. Fit over the first 0.5 rad of heading; soft-contact compliance adds ~0.8 mm (0.3 mm at
    half the contact time constant), hence the 1.5 mm bound."""
    rows, names, _ = scenarios
    traj = native.traj
    i = names[name]
    p = _row(basic, rows, i)
    sel = traj.theta[i] <= 0.5
    centre, radius = _fit_circle(traj.small_center[i][sel][:, :2])
    geo = tilted_geometry(p.object)
    R, shift = float(path_radius(p.object)), 0.5 * float(p.object.wheel_width) * np.cos(float(geo.alpha))
    assert float(geo.u_s) == pytest.approx(R + shift, rel=1e-12)
    assert radius == pytest.approx(R + shift, abs=1.5e-3)
    assert centre[0] == pytest.approx(-(R + shift), abs=1.5e-3)  # P = (-R, 0) shifted by b/2 cos(alpha)
    assert abs(centre[1]) < 0.5e-3


def test_low_friction_slips_where_the_rolling_model_says(native):
    """The rolling model's mu_required_max is the least friction with which rolling is possible (best lateral
    split between the wheels). The twin redistributes friction between its contacts the same way, so it slides
    (flag 512: slip speed > twin.slip_ratio = 1% of the wheel centre's speed) just below that value. Measured on
    this object: soft-contact creep stays at 0.3% of the speed down to mu = 0.99 mu_req and slip reaches 1.1% at
    0.97 mu_req and 6% at 0.9 mu_req; hence the +-10% / +5% test points."""
    m, rolling, names = native.m, native.rolling, native.names
    lo, hi, base = names["low_friction"], names["enough_friction"], names["slope_2.7"]
    assert m.slips[lo] and (m.flags[lo] & 512)
    assert not m.slips[hi] and m.flags[hi] == 0
    assert not m.slips[base]
    # Sliding shows where the paper looks: the path radius grows by far more than the rolling drift.
    assert m.d_max[lo] > rolling.d_max[lo] + 0.02
    # The twin measures the friction it uses, which saturates at mu_static when friction is short.
    assert m.mu_required_max[lo] <= 0.9 * rolling.mu_required_max[lo] * (1 + 1e-6)


def test_energy_is_not_created(basic, scenarios, native):
    """Kinetic + gravitational energy (0 at the release) never rises above the start by more than the explicit
    Euler integrator's first-order error: measured 0.4% of the gravity work at dt = 0.5 ms, halving with dt
    (benchmarks/records/twin.md); the bound is 1%. With MuJoCo's implicitfast integrator (native only) it never rises at
    all, and sliding dissipates a large share."""
    rows = scenarios[0]
    traj, names = native.traj, native.names
    for name, i in names.items():
        if name == "invalid":
            continue
        p = _row(basic, rows, i)
        weight = float(tilted_geometry(p.object).M) * 9.80665
        work = weight * np.sin(rows[i]["platform.slope"]) * np.ptp(traj.cog[i][:, 1])  # gravity's work, J
        assert traj.energy[i].max() <= 0.01 * work, name
    assert traj.energy[names["low_friction"]][-1] < -0.05  # J: sliding friction dissipates
    q = pdm.replace(basic, {"twin.integrator": "implicitfast", "simulation.duration": 2.0, "simulation.n_frames": 201})
    e = np.asarray(_batch.simulate(q, "twin").energy)
    assert e.max() <= 1e-9 and e[-1] < 0


def test_path_radius_drift_is_width_offset_plus_compliance_plus_slip(scenarios, native):
    """Where the twin's distance from P grows past R (the paper's d_max) and what drives it:

    1. geometry -- the wheel width: the small centre circles A at R + (b/2) cos(alpha), not P at R, so its
       distance from P grows to R + b cos(alpha) at a heading of pi (the rolling model's d_max, exact); it scales
       with b (thin wheels: 1/7 of it);
    2. contact compliance -- the soft contacts sink by micrometres, differently under each wheel, and MuJoCo's
       soft constraint settles each wheel at a speed-dependent offset; 1 um of difference changes R by ~0.14 mm.
       It adds ~2 mm here and shrinks with a stiffer contact (half the time constant: 4x stiffer, 6x smaller);
    3. slip -- with too little friction the wheels slide outwards and d_max grows without bound.
    """
    m, rolling, names = native.m, native.rolling, native.names
    base, stiff, thin, lo = names["slope_2.7"], names["stiff"], names["thin"], names["low_friction"]
    # 1. width offset (rolling model): proportional to b
    assert rolling.d_max[thin] / rolling.d_max[base] == pytest.approx(4 / 28, rel=0.02)
    # 2. compliance: positive, a few mm, reduced by a stiffer contact
    comp_base = m.d_max[base] - rolling.d_max[base]
    comp_stiff = m.d_max[stiff] - rolling.d_max[stiff]
    assert 0 < comp_base < 3.5e-3
    assert 0 < comp_stiff < comp_base / 3
    assert m.d_max[thin] - rolling.d_max[thin] < 3.5e-3
    # Compliance grows with speed: steeper slopes (faster rolling) drift more.
    comp_slopes = [m.d_max[names[f"slope_{d}"]] - rolling.d_max[names[f"slope_{d}"]] for d in TABLE1_SLOPES_DEG]
    assert np.all(np.diff(comp_slopes) > 0)
    # 3. slip dominates when friction is short
    assert m.d_max[lo] - rolling.d_max[lo] > 10 * comp_base


def test_invalid_row_is_flagged_not_raised(native):
    m, names = native.m, native.names
    i = names["invalid"]
    assert pdm.STATUS[int(m.status[i])] == "invalid" and (m.flags[i] & 1)
    assert np.isnan(m.t_quarter[i]) and np.isnan(m.R_max[i])


def test_trajectory_frame_and_fields(basic, native):
    """Trajectory conventions shared with the rolling model: origin at the small centre's start, heading 0,
    y down the slope, forces positive, slip velocities small while rolling."""
    traj, slip, names = native.traj, native.slip, native.names
    i = names["slope_2.7"]
    assert traj.t.shape == (len(names), 601) and traj.small_center.shape == (len(names), 601, 3)
    np.testing.assert_allclose(traj.small_center[i][0, :2], 0.0, atol=1e-12)
    assert traj.theta[i][0] == 0.0 and np.all(np.diff(traj.theta[i][:300]) >= -1e-9)
    assert traj.small_center[i][100, 1] > 0  # rolls down the slope (+y)
    assert np.all(traj.N_small[i][5:] > 0) and np.all(traj.N_big[i][5:] > 0)
    n_sum = traj.N_small[i] + traj.N_big[i]
    weight = float(tilted_geometry(basic.object).M) * 9.80665 * np.cos(float(basic.platform.slope))
    assert np.median(n_sum) == pytest.approx(weight, rel=0.05)
    assert np.max(slip.ratio_small[i][5:300]) < 0.01


# ------------------------------------------------------------------------------------------------------- MJX
MJX_DURATION, MJX_FRAMES = 3.5, 351  # just past t_quarter of the basic test (3.34 s)
FD_PATHS = ("platform.slope", "object.r_small", "object.r_big", "twin.solref_timeconst")
FD_REL = 1e-2  # central-difference step, relative: smaller steps resolve single contact events (FD noise)


@pytest.fixture(scope="module")
def mjx_setup(basic):
    """Rows for the backend comparison and the finite differences, one batch, 3.5 s horizon."""
    q = pdm.replace(
        basic,
        {"simulation.duration": MJX_DURATION, "simulation.n_frames": MJX_FRAMES, "twin.chunk_size": 16},
    )
    keys = (
        "platform.slope",
        "object.r_small",
        "object.r_big",
        "contact.mu_static",
        "contact.mu_dynamic",
        "twin.solref_timeconst",
    )
    base = {k: float(pdm.get(q, k)) for k in keys}
    rows = [
        dict(base),
        {**base, "platform.slope": np.radians(4.5)},
        {**base, "object.r_small": 0.028136},
        {**base, "contact.mu_static": 0.3, "contact.mu_dynamic": 0.3, "twin.solref_timeconst": 0.003},
    ]
    n_cmp = len(rows)
    for k in FD_PATHS:
        for sign in (1, -1):
            rows.append({**base, k: base[k] * (1 + sign * FD_REL)})
    return q, _rows_to_values(rows, keys), n_cmp


@pytest.fixture(scope="module")
def mjx(mjx_setup):
    q, values, _ = mjx_setup
    b, ax = pdm.batch(pdm.replace(q, {"twin.backend": "mjx"}), values)
    before = _batch._chunk_metrics._cache_size()
    m = _batch.evaluate(b, ax, "twin")
    return m, _batch._chunk_metrics._cache_size() - before


@pytest.mark.slow
def test_mjx_matches_native_mujoco(mjx_setup, mjx):
    """Same model, same fields, same float64 steps, arithmetic in a different order: measured differences are
    1e-8..3e-5 relative. The bounds are 10-50x tighter than the accuracy budget (0.5% t_quarter, 1 mm R_max)."""
    T_QUARTER_RTOL = 1e-4
    R_MAX_ATOL = 1e-4  # m; contact events (a wheel's contact off for one step) amplify rounding: 25 um seen
    A0_RTOL = 1e-4
    MU_ATOL = 2e-3  # measured friction use: a max over frames of a ratio of frame-averaged forces
    q, values, n_cmp = mjx_setup
    b, ax = pdm.batch(pdm.replace(q, {"twin.backend": "mujoco"}), values)
    mn = _batch.evaluate(b, ax, "twin")
    mm, _ = mjx
    np.testing.assert_allclose(mm.t_quarter[:n_cmp], mn.t_quarter[:n_cmp], rtol=T_QUARTER_RTOL)
    np.testing.assert_allclose(mm.R_max[:n_cmp], mn.R_max[:n_cmp], atol=R_MAX_ATOL)
    np.testing.assert_allclose(mm.a0[:n_cmp], mn.a0[:n_cmp], rtol=A0_RTOL)
    np.testing.assert_allclose(mm.mu_required_max[:n_cmp], mn.mu_required_max[:n_cmp], atol=MU_ATOL)
    np.testing.assert_array_equal(mm.flags, mn.flags)


@pytest.mark.slow
def test_second_mjx_call_does_not_recompile(mjx_setup, mjx):
    q, values, _ = mjx_setup
    m1, traces = mjx
    assert traces == 1  # one chunk, one compilation
    rev = {k: v[::-1].copy() for k, v in values.items()}
    b, ax = pdm.batch(pdm.replace(q, {"twin.backend": "mjx"}), rev)
    before = _batch._chunk_metrics._cache_size()
    m2 = _batch.evaluate(b, ax, "twin")
    assert _batch._chunk_metrics._cache_size() == before
    np.testing.assert_allclose(m2.t_quarter[::-1], m1.t_quarter, rtol=1e-12)


@pytest.fixture(scope="module")
def jac(mjx_setup):
    q = mjx_setup[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a non-finite derivative would fail here
        return _batch.jacobian_table(q, FD_PATHS, ("t_quarter", "a0", "R_max"), "twin")


# Relative tolerance of forward mode vs central differences, per (output, parameter). Measured errors: t_quarter
# 0.2-0.8%, a0 <1%, R_max vs radii 0.3%. R_max vs slope is a small sensitivity (0.8 mm per degree) that the
# contact events AD does not see (a wheel's contact switching off for a step) shift by ~9%: bound 20%.
FD_RTOL = {("R_max", "platform.slope"): 0.2, ("R_max", "twin.solref_timeconst"): 0.08}


@pytest.mark.slow
def test_forward_mode_derivatives_match_central_differences(mjx_setup, mjx, jac):
    q, _, n_cmp = mjx_setup
    m, _ = mjx
    assert jac["nonfinite"] == []
    for o in ("t_quarter", "a0", "R_max"):
        v = np.asarray(getattr(m, o))
        for j, k in enumerate(FD_PATHS):
            x = float(pdm.get(q, k))
            fd = (v[n_cmp + 2 * j] - v[n_cmp + 2 * j + 1]) / (2 * FD_REL * x)
            ad = jac["jacobian"][o][k]
            assert ad == pytest.approx(fd, rel=FD_RTOL.get((o, k), 0.02)), (o, k, ad, fd)
    # The twin agrees with the exact rolling model's derivative of t_quarter w.r.t. the slope.
    dr = jax.grad(lambda s: pdm.metrics(pdm.replace(q, {"platform.slope": s}), "rolling").t_quarter)(
        float(q.platform.slope)
    )
    assert jac["jacobian"]["t_quarter"]["platform.slope"] == pytest.approx(float(dr), rel=0.01)


def test_reverse_mode_needs_one_solver_iteration(basic):
    """MJX's solver is a while_loop: reverse mode only passes it with twin.iterations = 1 (refused up front)."""
    with pytest.raises(ValueError, match="iterations = 1"):
        _batch.jacobian_table(basic, ["platform.slope"], ["a0"], "twin", mode="reverse")


def test_nonfinite_derivatives_are_reported_not_dropped():
    value = np.array([1.0, 2.0])
    jac = np.array([[1.0, np.nan], [np.inf, 3.0]])
    with pytest.warns(RuntimeWarning, match="non-finite"):
        out = _batch.report_jacobian(value, jac, ["a", "b"], ["x", "y"])
    assert out["nonfinite"] == [("x", "b"), ("y", "a")]
    assert np.isnan(out["jacobian"]["x"]["b"]) and out["jacobian"]["y"]["b"] == 3.0


# ------------------------------------------------------------------------------------------------- snapshots
@pytest.mark.slow
def test_render_snapshots(basic, tmp_path):
    q = pdm.replace(basic, {"simulation.duration": 0.5, "simulation.n_frames": 51})
    traj = _batch.simulate(q, "twin")
    out = tmp_path / "snap.png"
    how = render_snapshots(q, traj, str(out), size=(160, 120))
    assert how in ("mujoco-egl", "mujoco-osmesa", "mujoco-glfw", "matplotlib")
    assert out.stat().st_size > 1000

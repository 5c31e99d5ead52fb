"""The general wheeled body (issue 28 foundation): description and rules (pdm.core.vehicle), the exact one-DOF
rolling of a compatible vehicle (pdm.core.vehicle_dynamics), checked against (a) the rolling model for the paper's
object as a one-axle vehicle, (b) an independent SciPy oracle (tests/reference_vehicle.py) for a two-axle body with
payloads, (c) energy conservation."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from reference_vehicle import Body, moment_residual

import pdm
from pdm.core import vehicle as V
from pdm.core import vehicle_dynamics as VD
from pdm.core.errors import ConfigError
from pdm.core.geometry import path_radius, tilted_geometry
from pdm.core.rolling_dynamics import contact_forces
from pdm.core.rolling_dynamics import dynamics as rolling_dynamics
from pdm.models import rolling

METRICS = ("R", "R_max", "t_quarter", "a0")


def _objects():
    """The basic test, with an axle rod, and six random valid objects/slopes/durations (seeded)."""
    base = pdm.Params()
    out = [base, pdm.replace(base, {"object.axle_mass": 0.05})]
    rng = np.random.default_rng(28)
    for _ in range(6):
        rs = rng.uniform(0.01, 0.05)
        out.append(
            pdm.replace(
                base,
                {
                    "object.r_small": rs,
                    "object.r_big": rs + rng.uniform(0.002, 0.02),
                    "object.wheel_width": rng.uniform(0.005, 0.04),
                    "object.axle_length": rng.uniform(0.1, 0.4),
                    "object.density": rng.uniform(500, 12000),
                    "object.axle_mass": rng.choice([0.0, rng.uniform(0.0, 0.2)]),
                    "platform.slope": math.radians(rng.uniform(0.5, 10)),
                    "simulation.duration": rng.uniform(1.0, 12.0),
                },
            )
        )
    return out


def _vehicle_metrics(p):
    return VD.metrics(V.from_object(p.object), p.platform.slope, p.simulation.duration)


# compiled once per module (eager op-by-op dispatch of the quadratures takes tens of seconds)
_metrics_jit = jax.jit(VD.metrics)
_trajectory_jit = jax.jit(VD.trajectory, static_argnums=(3, 4))
_dynamics_jit = jax.jit(VD.dynamics)


# ------------------------------------------------------------------------------------------ (a) the paper's object
@pytest.fixture(scope="module")
def paired():
    """The eight objects as one batch through the compiled, vmapped vehicle and rolling metrics (one compile each:
    ~30 s on the 2 shared cores, hence slow)."""
    objs = _objects()
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack([jnp.asarray(y, float) for y in x]), *objs)
    return jax.jit(jax.vmap(_vehicle_metrics))(batch), jax.jit(jax.vmap(rolling.metrics))(batch)


@pytest.mark.slow
@pytest.mark.parametrize("k", METRICS)
def test_paper_object_as_one_axle_vehicle_matches_rolling_compiled(paired, k):
    """Every metric of every row within the suite's few-ulp rule (conftest.ULP_RTOL, 8 ulp). The composite's sums
    run in tilted_geometry's order, R is eq. (7) itself, and the motion goes through the same motion.theta_max /
    swing calls on the same w(theta), so eagerly the coefficients are equal to the last bit (the coefficient test
    below); compiled, XLA compiles the two programs differently (the instruction was not traced). Measured
    (2-core AMD EPYC): 7 of 8 rows bit-identical in R, R_max, t_quarter, a0; the eighth
    (axle_mass 0.19 kg) 1 ulp off in t_quarter and 2 ulp in a0."""
    from conftest import ULP_RTOL

    mv, mr = paired
    np.testing.assert_allclose(np.asarray(getattr(mv, k)), np.asarray(getattr(mr, k)), rtol=ULP_RTOL, atol=0)


@pytest.mark.parametrize("i", range(8))
def test_paper_object_coefficients_are_bit_identical(i):
    """Mass, CoG, inertia and the equation's coefficients J, G of the one-axle vehicle equal tilted_geometry's and
    rolling_dynamics' exactly (eager), and both wheels' apexes sit at A (to rounding: 1e-15 m)."""
    p = _objects()[i]
    v = V.from_object(p.object)
    d, dv = rolling_dynamics(p), VD.dynamics(v, p.platform.slope)
    assert float(dv.J) == float(d.J) and float(dv.G) == float(d.G) and float(dv.G_y) == 0.0
    assert float(dv.R) == float(path_radius(p.object))
    geo = tilted_geometry(p.object)
    c = V.composite(v)
    assert float(c.M) == float(geo.M)
    assert float(c.s_G_axle[0]) == float(geo.s_G)
    assert float(c.I_t_axle[0]) == float(geo.I_t) and float(c.I_a_axle[0]) == float(geo.I_a)
    np.testing.assert_allclose(np.asarray(V.apex_mismatch(v)), 0.0, rtol=0, atol=1e-15)


@pytest.mark.slow
def test_vehicle_metrics_are_differentiable_like_rolling():
    """Forward-mode derivatives through the vehicle equal the rolling model's (d t_quarter / d slope)."""
    p = pdm.Params()

    def tq(f):
        return lambda s: f(pdm.replace(p, {"platform.slope": s})).t_quarter

    a = jax.jacfwd(tq(_vehicle_metrics))(p.platform.slope)
    b = jax.jacfwd(tq(rolling.metrics))(p.platform.slope)
    np.testing.assert_allclose(float(a), float(b), rtol=1e-12)


# ------------------------------------------------------------------------------------------ (b) two axles + payload
ALPHA1 = 0.035
PHI1 = math.radians(35.0)
BOX = dict(size=(0.12, 0.10, 0.04), center=(0.85 * math.cos(0.3), 0.85 * math.sin(0.3), 0.08), mass=1.0)
POINT = dict(mass=0.3, cog=(0.7, 0.35, 0.05), inertia=np.diag([2e-4, 3e-4, 4e-4]))


def _two_axle_vehicle():
    obj = pdm.Params().object
    first = V.from_object(obj)  # axle 0: the paper's object (with its axle rod slot, massless)
    alpha0 = first.axles[0].tilt
    w2 = V.wheel_on_cone(0.025, 0.02, ALPHA1, axle=1, density=2700.0)
    w3 = V.wheel_on_cone(0.033, 0.02, ALPHA1, axle=1, density=2700.0)
    collar = V.Collar(0.05, 0.5 * (w2.position + w3.position), 0.004, float(w3.position - w2.position) - 0.02, 1)
    payloads = (V.Payload.box(**BOX), V.Payload.point(**POINT))
    v = V.Vehicle(
        (*first.wheels, w2, w3),
        (V.Axle(0.0, alpha0), V.Axle(PHI1, ALPHA1)),
        (collar,),
        payloads,
    )
    return V.require_compatible(v)


def _oracle_body(v):
    axles = [(float(a.angle), float(a.tilt)) for a in v.axles]
    wheels = [(float(w.radius), float(w.width), float(w.position), float(w.density), w.axle) for w in v.wheels]
    collars = [(float(c.mass), float(c.position), float(c.radius), float(c.length), c.axle) for c in v.collars]
    box = BOX
    a, b, c = box["size"]
    m = box["mass"]
    box_inertia = np.diag([b**2 + c**2, a**2 + c**2, a**2 + b**2]) * m / 12
    payloads = [(m, box["center"], box_inertia), (POINT["mass"], POINT["cog"], POINT["inertia"])]
    return Body(axles, wheels, collars, payloads)


def test_two_axle_body_rolls_without_slip():
    """The oracle's own kinematics: every contact point of the compatible body is on the surface and at rest."""
    speeds = _oracle_body(_two_axle_vehicle()).contact_speeds()
    assert np.abs(speeds).max() < 1e-12


@pytest.mark.slow
def test_two_axle_inertia_against_oracle():
    """J and the potential from the composite vs the oracle's rotated parts (at several headings: the spinning
    assemblies' J stays constant)."""
    v = _two_axle_vehicle()
    body = _oracle_body(v)
    beta = math.radians(2.7)
    d = VD.dynamics(v, beta)
    for th in (0.0, 0.4, 1.3, 2.9):
        assert abs(body.J(th) - float(d.J)) <= 1e-12 * float(d.J)
        dV = body.V(th, beta) - body.V(0.0, beta)
        assert abs(dV - float(d.potential(th))) <= 1e-12 * abs(float(d.G))


@pytest.mark.slow
@pytest.mark.parametrize("duration", [4.0, 12.0])  # before and after the turning point (t_turn 5.90 s)
def test_two_axle_metrics_against_scipy(duration):
    """t_quarter, the turning time and R_max vs DOP853 at rtol 1e-11: agreement 1e-8 relative in times (the
    oracle's tolerance with a 1e-6 rad central-difference force; the quadratures are ~1e-12) and 1e-9 m in R_max
    (measured: ~1e-12 relative, ~1e-13 m)."""
    v = _two_axle_vehicle()
    beta = math.radians(2.7)
    m = _metrics_jit(v, beta, duration)
    body = _oracle_body(v)
    sol = body.solve(beta, duration)
    tq = sol.t_events[0][0]
    assert abs(float(m.t_quarter) - tq) <= 1e-8 * tq
    if len(sol.t_events[1]):
        t_turn = sol.t_events[1][0]
        assert abs(float(m.t_turn) - t_turn) <= 1e-8 * t_turn
        assert abs(float(m.theta_max) - sol.sol(t_turn)[0]) < 1e-8
    else:
        assert float(m.t_turn) > duration
    ts = np.linspace(0.0, duration, 4001)
    R, dist = body.ref_distance_from_P(sol.sol(ts)[0], v.reference)
    k = int(np.argmax(dist))
    fine = np.linspace(ts[max(k - 1, 0)], ts[min(k + 1, len(ts) - 1)], 2001)
    R_max = body.ref_distance_from_P(sol.sol(fine)[0], v.reference)[1].max()
    assert abs(float(m.R) - R) < 1e-12
    assert abs(float(m.R_max) - R_max) < 1e-9


# ------------------------------------------------------------------------------------------ (c) energy
@pytest.mark.slow
def test_energy_is_conserved():
    """RK4 (2.5 ms steps) of the two-axle vehicle: T + V constant to 1e-9 of the largest kinetic energy over 12 s
    (past the turning point, back again)."""
    v = _two_axle_vehicle()
    tr = _trajectory_jit(v, math.radians(2.7), 12.0, 1201, 4)
    d = VD.dynamics(v, math.radians(2.7))
    ke_max = float(jnp.max(0.5 * d.J * tr.theta_dot**2))
    assert ke_max > 0
    drift = float(jnp.max(jnp.abs(tr.energy - tr.energy[0])))
    assert drift <= 1e-9 * ke_max
    # the trajectory's heading at t_quarter is pi/2 (the exact metrics and the time-stepped motion agree)
    m = _metrics_jit(v, math.radians(2.7), 12.0)
    th_q = np.interp(float(m.t_quarter), np.asarray(tr.t), np.asarray(tr.theta))
    assert abs(th_q - 0.5 * math.pi) < 1e-4  # linear interpolation between 10 ms frames


@pytest.mark.slow
def test_trajectory_of_paper_object_matches_rolling():
    """The time-stepped heading and the small wheel's radius about A equal the rolling model's trajectory."""
    p = pdm.Params()
    tr = _trajectory_jit(V.from_object(p.object), p.platform.slope, p.simulation.duration, 601, 4)
    ref = jax.jit(rolling.trajectory)(p)
    np.testing.assert_allclose(np.asarray(tr.theta), np.asarray(ref.theta), rtol=0, atol=1e-13)
    u = jnp.hypot(tr.ref_center[:, 0], tr.ref_center[:, 1])
    np.testing.assert_allclose(np.asarray(u), float(tilted_geometry(p.object).u_s), rtol=1e-14)


# ------------------------------------------------------------------------------------------ rules
def test_composite_cog_and_mass():
    v = _two_axle_vehicle()
    c = V.composite(v)
    parts = [(w.mass, float(w.position) * np.asarray(v.axles[w.axle].direction())) for w in v.wheels]
    parts += [(c_.mass, float(c_.position) * np.asarray(v.axles[c_.axle].direction())) for c_ in v.collars]
    parts += [(p.mass, np.asarray(p.cog)) for p in v.payloads]
    M = sum(float(m) for m, _ in parts)
    cog = sum(float(m) * r for m, r in parts) / M
    assert abs(float(c.M) - M) < 1e-12 * M
    np.testing.assert_allclose(np.asarray(c.cog), cog, rtol=1e-12, atol=1e-15)
    assert float(c.M_chassis) == pytest.approx(1.3)


def test_apex_mismatch_refused_with_the_numbers():
    v = V.from_object(pdm.Params().object)
    w0 = v.wheels[0]
    bad = V.Vehicle((V.Wheel(w0.radius, w0.width, w0.position + 1e-4, w0.density, 0), v.wheels[1]), v.axles, v.collars)
    np.testing.assert_allclose(np.asarray(V.apex_mismatch(bad)), [1e-4, 0.0], atol=1e-12)
    with pytest.raises(ConfigError) as e:
        V.require_compatible(bad)
    msg = str(e.value)
    assert "\n" not in msg and "vehicle.wheels[0].position" in msg and "0.1 mm" in msg and "0.001 mm" in msg
    # within a stated, larger tolerance it passes
    loose = V.Vehicle(bad.wheels, bad.axles, bad.collars, apex_tolerance=2e-4)
    assert V.require_compatible(loose) is loose


def _bad(**kw):
    v = _two_axle_vehicle()
    parts = dict(wheels=v.wheels, axles=v.axles, collars=v.collars, payloads=v.payloads)
    parts.update(kw)
    return lambda: V.Vehicle(**parts)


@pytest.mark.parametrize(
    "build, field, words",
    [
        (
            lambda: _bad(wheels=(*_two_axle_vehicle().wheels[:3], V.Wheel(0.03, 0.02, 0.9, 7975.0, 5)))(),
            "vehicle.wheels[3].axle",
            "must name an axle",
        ),
        (lambda: _bad(wheels=_two_axle_vehicle().wheels[:2])(), "vehicle.axles[1]", "carries no wheel"),
        (
            lambda: _bad(
                wheels=(
                    *_two_axle_vehicle().wheels,
                    V.Wheel(0.03, 0.02, float(_two_axle_vehicle().wheels[0].position) + 0.01, 7975.0, 0),
                )
            )(),
            "vehicle.wheels[4]",
            "overlaps vehicle.wheels[0]",
        ),
        (
            lambda: _bad(
                wheels=(*_two_axle_vehicle().wheels[:2], V.wheel_on_cone(0.03, 0.02, ALPHA1, axle=1)),
                axles=(V.Axle(0.0, _two_axle_vehicle().axles[0].tilt), V.Axle(0.002, ALPHA1)),
            )(),
            "vehicle.wheels[2]",
            "overlaps vehicle.wheels[0]",
        ),
        (
            lambda: _bad(
                payloads=(V.Payload.point(0.2, (float(_two_axle_vehicle().wheels[1].position), 0.0, 0.02)),)
            )(),
            "vehicle.payloads[0]",
            "inside vehicle.wheels[1]",
        ),
        (lambda: _bad(payloads=(V.Payload.point(-1.0, (0.5, 0.2, 0.05)),))(), "vehicle.payloads[0].mass", ">= 0"),
        (
            lambda: _bad(
                payloads=(
                    V.Payload(
                        1.0,
                        np.array([0.5, 0.2, 0.2]),
                        np.eye(3) * 1e-3,
                        np.array([0.5, 0.2, 0.05]),
                        np.array([0.1, 0.1, 0.05]),
                    ),
                )
            )(),
            "vehicle.payloads[0].cog",
            "outside its box",
        ),
        (
            lambda: V.Payload.box((0.1, 0.1, 0.1), (0.5, 0.2, 0.1), mass=1.0, cog=(0.5, 0.2, 0.12)),
            "payload.inertia",
            "off its centre",
        ),
        (
            lambda: _bad(collars=(V.Collar(0.1, float(_two_axle_vehicle().wheels[2].position), 0.004, 0.05, 1),))(),
            "vehicle.collars[0].position",
            "inside vehicle.wheels[2]",
        ),
        (lambda: _bad(axles=(V.Axle(0.0, 0.0), V.Axle(PHI1, ALPHA1)))(), "vehicle.axles[0].tilt", "(0, 90) deg"),
        (lambda: _bad(axles=(V.Axle(0.0, 0.03), V.Axle(2 * math.pi, ALPHA1)))(), "vehicle.axles[1].angle", "one axle"),
    ],
)
def test_bad_vehicles_are_one_line_errors(build, field, words):
    with pytest.raises(ConfigError) as e:
        build()
    msg = str(e.value)
    assert "\n" not in msg and field in msg and words in msg, msg


def test_paper_object_vehicle_passes_the_rules_with_its_axle_rod():
    """The axle rod abuts both wheels' inner faces (a collar may touch a wheel, not enter it)."""
    v = V.from_object(pdm.replace(pdm.Params(), {"object.axle_mass": 0.05}).object)
    assert V.require_compatible(v) is v and v.reference == 0


# ------------------------------------------------------------------------------------------ normal loads, tipping
def _tricycle(payload_cog=(0.8, 0.0, 0.06)):
    """Three wheels on three radial axles (one each, tilt 2 deg) and a 1 kg box on the chassis."""
    tilt = math.radians(2.0)
    axles = tuple(V.Axle(a, tilt) for a in (-0.4, 0.0, 0.4))
    wheels = tuple(V.wheel_on_cone(r, 0.02, tilt, axle=k) for k, r in enumerate((0.03, 0.035, 0.03)))
    box = V.Payload.box((0.1, 0.1, 0.04), payload_cog, mass=1.0)
    return V.require_compatible(V.Vehicle(wheels, axles, (), (box,)))


@pytest.mark.slow
def test_normal_loads_of_the_paper_object_equal_rolling():
    """One axle, two wheels (determinate): the loads from the chassis-frame balance equal
    rolling_dynamics.contact_forces (another derivation: the moment about the travel direction) to 1e-10."""
    p = pdm.Params()
    v = V.from_object(p.object)
    d = rolling_dynamics(p)
    for th in (0.0, 0.7, 1.57, 2.5):
        thd = jnp.sqrt(d.w(th))
        cf = contact_forces(d, th, thd, d.accel(th, thd))
        nl = VD.normal_loads(v, p.platform.slope, th, thd)
        np.testing.assert_allclose(np.asarray(nl.N), [float(cf.N_s), float(cf.N_b)], rtol=1e-10)
        assert nl.determinate and float(nl.margin) > 0 and not bool(nl.tips)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["tricycle", "two_axles"])
def test_normal_loads_satisfy_newton_euler_of_the_oracle(which):
    """The loads close the oracle's own balance of moments about A (its H from rotated parts) to 1e-9 N m and the
    normal force balance to 1e-9 N, at several points of the swing (theta, theta' from the energy integral)."""
    v = _tricycle() if which == "tricycle" else _two_axle_vehicle()
    body = _oracle_body(v) if which == "two_axles" else _tricycle_body(v)
    beta = math.radians(2.7)
    d = VD.dynamics(v, beta)
    P = np.asarray(VD.contact_points(v))
    assert np.abs(P[:, 2]).max() < 1e-12
    for th in (0.0, 0.6, 1.4, 2.2):
        thd = float(jnp.sqrt(d.w(th)))
        nl = VD.normal_loads(v, beta, th, thd)
        res_m, res_f = moment_residual(body, beta, th, thd, float(d.accel(th)), P, np.asarray(nl.N))
        assert abs(res_f) < 1e-9
        if nl.determinate:
            assert np.abs(res_m[:2]).max() < 1e-9, res_m
        # the centre of pressure is the loads' resultant point (every admissible split shares it)
        cop = (np.asarray(nl.N) @ P[:, :2]) / np.sum(np.asarray(nl.N))
        np.testing.assert_allclose(np.asarray(nl.cop), cop, atol=1e-9)
    assert nl.determinate == (which == "tricycle")


def _tricycle_body(v):
    axles = [(float(a.angle), float(a.tilt)) for a in v.axles]
    wheels = [(float(w.radius), float(w.width), float(w.position), float(w.density), w.axle) for w in v.wheels]
    p = v.payloads[0]
    return Body(axles, wheels, (), [(float(p.mass), np.asarray(p.cog), np.asarray(p.inertia))])


def test_tipping_flag():
    """A payload hung beyond the support tips the vehicle (margin < 0, a wheel's load below zero); inside it does
    not. One axle: a 5 kg point mass on the chassis beyond the big wheel's contact; the tricycle: its box moved
    outside the triangle of contacts."""
    p = pdm.Params()
    obj = V.from_object(p.object)
    big_s = float(obj.wheels[1].position)
    beta = p.platform.slope
    for x, tips in ((big_s + 0.25, True), (0.5 * (big_s + float(obj.wheels[0].position)), False)):
        v = V.Vehicle(obj.wheels, obj.axles, obj.collars, (V.Payload.point(5.0, (x, 0.0, 0.05)),))
        nl = VD.normal_loads(v, beta, 0.0, 0.0)
        assert bool(nl.tips) == tips and (float(jnp.min(nl.N)) < 0) == tips
    inside = VD.normal_loads(_tricycle(), beta, 0.0, 0.0)
    outside = VD.normal_loads(_tricycle((0.5, 0.0, 0.06)), beta, 0.0, 0.0)
    assert not bool(inside.tips) and float(jnp.min(inside.N)) > 0
    assert bool(outside.tips) and float(jnp.min(outside.N)) < 0


def test_a_batch_of_objects_builds_a_batched_vehicle_without_checks():
    """A batched ObjectParams gives a batched vehicle (rules are checked on concrete scalars only, as for Params)."""
    p, _ = pdm.batch(pdm.Params(), {"object.r_small": [0.028, 0.03]})
    v = V.from_object(p.object)
    assert np.shape(v.wheels[0].radius) == (2,) and v.reference == 0

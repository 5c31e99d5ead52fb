"""Where a run ends (pdm.core.ending): rest and stop in the rigid rolling model, checked against independent numbers --
the energy integral, the time-stepped RK4 trajectory, a brute-force search over points of the parts' surfaces, finite
differences -- and against the native MuJoCo twin with the stop as geometry (pdm.models.twin.scene)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pdm

pdm.setup_jax()

import jax  # noqa: E402

from pdm.core.ending import STOP_EDGE, STOP_POST, Stop, end_state, part_cylinders, stop_gap  # noqa: E402
from pdm.core.errors import ConfigError  # noqa: E402
from pdm.core.params import Params, bounds_of, replace  # noqa: E402
from pdm.models import rolling  # noqa: E402

END = jax.jit(end_state)
EDGE = Stop(STOP_EDGE, 0.0, 0.5, 0.0, 0.0)  # a wall along the contour line, 0.5 m down the slope
POST = Stop(STOP_POST, -0.38, 0.50, 0.0, 0.01)  # a 10 mm post the axle meets


def _p(**kw):
    return replace(Params(), {k.replace("__", "."): v for k, v in kw.items()})


def test_release_heading_rule():
    assert bounds_of("release.heading") == (-0.5 * math.pi, 0.5 * math.pi)
    with pytest.raises(ConfigError, match=r"release.heading.*\(-90, 90\) deg"):
        _p(release__heading=math.radians(90))
    assert float(_p(release__heading="30 deg").release.heading) == pytest.approx(math.radians(30))


@pytest.mark.slow
@pytest.mark.parametrize("psi", [0.0, 20.0, -15.0])
def test_swing_without_resistance_is_the_energy_integral(psi):
    """c_rr = 0: energy is conserved, so the swing from theta_0 turns at pi - theta_0 (the mirror about pi/2, where
    the potential -G sin(theta) is the same); its time agrees with the RK4 trajectory's turning point."""
    p = _p(release__heading=math.radians(psi))
    e = END(p)
    assert not bool(e.at_rest) and not bool(e.hit)
    assert float(e.turns[0]) == pytest.approx(math.pi - math.radians(psi), abs=1e-9)
    q = replace(p, {"simulation.duration": 1.2 * float(e.turn_times[0]), "simulation.n_frames": 12001})
    tr = rolling.trajectory(q)
    k = int(np.argmax(np.asarray(tr.theta)))
    assert float(np.asarray(tr.t)[k]) == pytest.approx(float(e.turn_times[0]), abs=2e-3)  # RK4 frame 0.6-0.8 ms
    # the amplitude and the timing change with the heading: a smaller swing, a different half period
    if psi:
        e0 = END(_p())
        assert abs(float(e.turn_times[0]) - float(e0.turn_times[0])) > 0.05


@pytest.mark.slow
def test_rest_turning_points_match_rk4():
    """With rolling resistance the half swings' closed forms reproduce every turning point of the time-stepped
    RK4 trajectory (rolling.trajectory: both directions, resistance smoothed over |theta'| < 1e-3 rad/s), and the
    object rests where the static resistance holds it (|G cos| <= C (H0 + H1 sin))."""
    p = _p(contact__rolling_resistance=0.003, release__heading=math.radians(30))
    e = END(p)
    assert bool(e.at_rest) and int(e.swings) > 3
    turns = np.asarray(e.turns)[: int(e.swings)]
    times = np.asarray(e.turn_times)[: int(e.swings)]
    q = replace(
        p, {"simulation.duration": float(times[-1]) + 1, "simulation.n_frames": 40001, "simulation.substeps": 2}
    )
    tr = rolling.trajectory(q)
    th, thd, t = (np.asarray(a) for a in (tr.theta, tr.theta_dot, tr.t))
    sc = np.flatnonzero(np.sign(thd[1:]) != np.sign(thd[:-1]))
    sc = sc[th[sc] != th[0]][: len(turns) - 1]  # the RK4's turning points (the last one it creeps past)
    np.testing.assert_allclose(th[sc + 1], turns[: len(sc)], atol=2e-4)
    np.testing.assert_allclose(t[sc + 1], times[: len(sc)], atol=5e-3)
    d = pdm.core.rolling_dynamics.dynamics(p)
    h = float(e.heading)
    assert d.G * abs(math.cos(h)) <= d.C * (d.H0 + d.H1 * math.sin(h)) + 1e-9
    assert float(e.time) <= float(e.t_stop)
    xy = np.asarray(part_cylinders(p, h)[0].c[:2])
    assert (float(e.x), float(e.y)) == pytest.approx(tuple(xy), abs=1e-12)


_CYLINDERS = jax.jit(part_cylinders)  # the scans below call it thousands of times


def _surface_points(p, th, n=360):
    """Points on every part's surface (rims, faces' edges and lines along the sides), numpy, independent of the
    support-function formula."""
    out = []
    for c in _CYLINDERS(p, th):
        c0, a, hl, r = (np.asarray(x, dtype=float) for x in c)
        u = np.cross(a, [0.0, 0.0, 1.0])
        u /= np.linalg.norm(u)
        v = np.cross(a, u)
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        ring = r * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v)
        for s in np.linspace(-1, 1, 41):
            out.append(c0 + s * hl * a + ring)
    return np.concatenate(out)


@pytest.mark.slow
@pytest.mark.parametrize("stop", [EDGE, POST], ids=["edge", "post"])
def test_first_contact_matches_brute_force(stop):
    """The first heading at which any sampled surface point reaches the stop, on a 0.0005 rad scan, brackets the
    contact heading found from the support functions (the scan's step and the sampling of the rims bound the gap)."""
    p = _p(release__heading=math.radians(20))
    e = END(p, stop)
    assert bool(e.hit) and bool(e.starts_clear)
    assert abs(float(stop_gap(p, stop, e.heading))) < 1e-9

    def touches(th):
        P = _surface_points(p, th)
        if stop.kind == STOP_EDGE:
            return bool(np.any(P[:, 1] >= stop.y))
        return bool(np.any(np.hypot(P[:, 0] - stop.x, P[:, 1] - stop.y) <= stop.radius))

    # a 0.01 rad scan finds the first step that touches, a 0.0005 rad scan of the step before it the heading (the
    # object only approaches the stop before the contact: nothing touches and leaves within one coarse step)
    coarse = next(
        (th for th in np.arange(float(p.release.heading), float(e.heading) + 0.02, 0.01) if touches(th)), None
    )
    assert coarse is not None
    first = next((th for th in np.arange(coarse - 0.01, coarse + 0.0005, 0.0005) if touches(th)), None)
    assert first is not None
    assert float(e.heading) == pytest.approx(first, abs=1e-3)
    assert 0 < float(e.time) < float(END(p).turn_times[0])
    assert float(e.speed) > 0.1


@pytest.mark.slow
def test_contact_heading_derivative_matches_finite_differences():
    """d(heading at contact)/d(slope, release heading) by the IFT against central differences."""

    def f(x):
        q = replace(Params(), {"platform.slope": x[0], "release.heading": x[1]})
        e = end_state(q, EDGE)
        return jax.numpy.stack([e.heading, e.time, e.x])

    x0 = np.array([math.radians(2.7), math.radians(20)])
    J = np.asarray(jax.jit(jax.jacfwd(f))(x0))
    h = 1e-6
    fj = jax.jit(f)
    for i in range(2):
        dx = np.zeros(2)
        dx[i] = h
        fd = (np.asarray(fj(x0 + dx)) - np.asarray(fj(x0 - dx))) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-4, atol=1e-6)


def test_a_stop_touching_the_start_is_not_clear():
    p = _p()
    e = end_state(p, Stop(STOP_EDGE, 0.0, 0.01, 0.0, 0.0), n_swings=2)
    assert not bool(e.starts_clear) and not bool(e.hit) and not bool(e.at_rest)


mujoco = pytest.importorskip("mujoco")


@pytest.mark.slow
@pytest.mark.parametrize("stop", [EDGE, POST], ids=["edge", "post"])
def test_stop_in_the_twin(stop):
    """The native MuJoCo twin with the stop as geometry meets it where the rigid model does: measured 0.1-0.4 mm,
    0.01 deg, 0.2 ms and 0.1% in speed (contact compliance, a 0.5 ms step); asserted at 1 mm, 0.05 deg, 2 ms, 1%."""
    from pdm.models.twin.scene import simulate_end

    p = _p(release__heading=math.radians(20))
    e = END(p, stop)
    te = simulate_end(p, stop, duration=5.0)
    assert te.hit
    assert math.hypot(te.x - float(e.x), te.y - float(e.y)) < 1e-3
    assert abs(te.heading - float(e.heading)) < math.radians(0.05)
    assert abs(te.time - float(e.time)) < 2e-3
    assert te.speed == pytest.approx(float(e.speed), rel=0.01)


@pytest.mark.slow
def test_rest_in_the_twin():
    """Rolling resistance as MuJoCo rolling friction (condim 6, c_rr r_i, noslip iterations): the twin swings
    through the same turning points (0.2-0.4 deg) and rests within 0.5 deg of the rigid rest heading (measured
    0.41 deg, 6 mm: the rest sits in the resistance's dead band, where small energy differences move it)."""
    from pdm.models.twin.scene import simulate_end

    p = _p(contact__rolling_resistance=0.003, release__heading=math.radians(30))
    e = END(p)
    te = simulate_end(p, None, duration=70.0)
    assert te.at_rest
    assert abs(te.heading - float(e.heading)) < math.radians(0.5)
    assert abs(te.time - float(e.time)) < 1.0

"""Exact solution of a one-degree-of-freedom rolling motion from its energy integral.

Both analytical models reduce to one coordinate, the heading theta, with theta-dot^2 = w(theta) known in closed form
(energy, or the linear first-order equation dw/dtheta = P(theta) - q w when rolling resistance acts). Then:

* the time to reach a heading is a quadrature in theta, t(theta1) = int_0^theta1 dtheta / sqrt(w). The
  substitution theta = theta1 sin^2(pi u / 2) removes the inverse-square-root singularities at both ends (w ~ theta
  at the release, w ~ theta_max - theta at a turning point), leaving an analytic integrand on which Gauss-Legendre
  converges exponentially;
* the turning point theta_max (w = 0) and the heading reached at a given time are roots, found by bracketing and
  Newton steps under ``stop_gradient`` and differentiated by the implicit function theorem, never through an
  iteration count;
* trajectories on a time grid come from a fixed-step RK4 ``lax.scan`` of theta'' = f(theta, theta').
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from .derivatives import plain_ad_active
from .rigid import rk4_step

__all__ = ["Swing", "SwingModel", "hermite_interp", "integrate", "swing", "swing_times", "theta_max", "time_to"]

_N_QUAD = 48
_X, _W = np.polynomial.legendre.leggauss(_N_QUAD)
_U = 0.5 * (_X + 1.0)  # nodes on (0, 1)
_WU = 0.5 * _W


def time_to(w_fn, theta1):
    """t(theta1) = int_0^theta1 dtheta / sqrt(w(theta)) [s]; ``w_fn`` maps theta [rad] to theta-dot^2 [1/s^2].

    Exact to ~1e-13 relative for the models here (48-node Gauss-Legendre on the analytic, de-singularised
    integrand). ``theta1`` may equal the turning point theta_max.
    """
    u = jnp.asarray(_U)
    s = jnp.sin(0.5 * jnp.pi * u)
    c = jnp.cos(0.5 * jnp.pi * u)
    theta = theta1 * s**2
    dtheta_du = theta1 * jnp.pi * s * c
    w = jax.vmap(w_fn)(theta)
    return jnp.sum(jnp.asarray(_WU) * dtheta_du / jnp.sqrt(jnp.maximum(w, 1e-300)))


def _ift(f, x_sg):
    """One Newton step from a converged root ``x_sg`` whose derivative w.r.t. parameters closed over by ``f`` is
    the implicit-function-theorem one: dx/dp = -(df/dp) / (df/dx)."""
    x_sg = lax.stop_gradient(x_sg)
    dfdx = lax.stop_gradient(jax.grad(f)(x_sg))
    return x_sg - f(x_sg) / dfdx


def theta_max(w_fn, upper=jnp.pi, n_iter=6, w_nodiff=None):
    """First root of w on (0, upper]: the turning point of the first swing [rad].

    Requires w > 0 just after the release and w(upper) <= 0 (true for both models: w(pi) = 0 without
    dissipation, < 0 with it). Newton from ``upper`` safeguarded by a bracket, then an IFT step. Pass
    ``w_nodiff``, the same function over stop_gradient'ed parameters, so that forward-mode AD does not carry
    tangents through the iterations (only the final IFT step needs them).
    """
    w_it = w_fn if w_nodiff is None else w_nodiff
    dw = jax.grad(w_it)

    def body(_, state):
        lo, hi, x = state
        fx = w_it(x)
        lo = jnp.where(fx > 0, x, lo)
        hi = jnp.where(fx > 0, hi, x)
        step = fx / dw(x)
        xn = x - step
        ok = (xn >= lo) & (xn <= hi) & jnp.isfinite(xn)  # inclusive: a converged step may round onto hi
        return lo, hi, jnp.where(ok, xn, 0.5 * (lo + hi))

    upper = lax.stop_gradient(jnp.asarray(upper, dtype=float))
    state = (jnp.zeros_like(upper), upper, upper)
    _, _, root = lax.fori_loop(0, n_iter, body, state)
    # Without dissipation the root sits exactly at pi, where w'(pi) != 0: the IFT step is well defined.
    return _ift(w_fn, root)


# Chebyshev machinery on u in [0, 1] (x = 2u - 1), n points of the first kind.
_NC = 20  # 1e-12 relative on t_quarter and t_turn (measured against 48-node Gauss-Legendre)
_XC = np.cos(np.pi * (np.arange(_NC) + 0.5) / _NC)
_UC = 0.5 * (_XC + 1.0)
_VAND = np.polynomial.chebyshev.chebvander(_XC, _NC - 1)
_TO_COEF = np.linalg.inv(_VAND)  # values at the nodes -> Chebyshev coefficients
_INT = np.stack(
    [np.polynomial.chebyshev.chebint(np.eye(_NC)[k], lbnd=-1.0, scl=0.5) for k in range(_NC)], axis=1
)  # coefficients of g -> coefficients of int_0^u g du'   (shape (NC + 1, NC))
_T_COEF = _INT @ _TO_COEF


_NG = 33  # equispaced u samples used to bracket a time before Newton steps
_UG = np.linspace(0.0, 1.0, _NG)
_VG = np.polynomial.chebyshev.chebvander(2 * _UG - 1, _NC)  # (NG, NC + 1): values of T_k on the samples


def _dot(a, b):
    """a . b over the last axis as a product and a sum: under ``vmap`` a ``@`` of two per-row vectors is a batched
    1 x n by n x 1 matmul, which XLA's CPU backend runs one tiny matmul per row (measured 18.8 ms against 1.7 ms
    for 32,768 rows of 20; benchmarks/README.md, issue 30)."""
    return jnp.sum(a * b, axis=-1)


def _clenshaw(coef, u):
    """Chebyshev series on u in [0, 1] at one point by Clenshaw's recurrence, unrolled at trace time so that XLA
    fuses it into one elementwise kernel over a vmapped batch (used for the derivative-free Newton iterations)."""
    x = 2.0 * u - 1.0
    b1 = b2 = jnp.zeros_like(x)
    for j in range(coef.shape[0] - 1, 0, -1):
        b1, b2 = coef[j] + 2 * x * b1 - b2, b1
    return coef[0] + x * b1 - b2


def _basis(u, n):
    """(T_0(x), ..., T_{n-1}(x)) at x = 2u - 1 by the three-term recurrence (unrolled)."""
    x = 2.0 * u - 1.0
    out = [jnp.ones_like(x), x]
    for _ in range(n - 2):
        out.append(2 * x * out[-1] - out[-2])
    return jnp.stack(out[:n])


@jax.custom_jvp
def _time_of_u(u, g):
    """t(u) = int_0^u g(u') du' from the node values g of dt/du (a quadrature-weight vector dotted with g)."""
    return _dot(_basis(u, _NC + 1), jnp.asarray(_T_COEF) @ g)


@_time_of_u.defjvp
def _time_of_u_jvp(primals, tangents):
    # Written by hand so that forward mode pushes each tangent through one 20-term dot product instead of the
    # coefficient matrix: dt = w(u) . dg + g(u) du, with w(u) the quadrature weights and g(u) = dt/du.
    u, g = primals
    du, dg = tangents
    w = _basis(u, _NC + 1) @ jnp.asarray(_T_COEF)
    g_at_u = _dot(_basis(u, _NC) @ jnp.asarray(_TO_COEF), g)
    return _dot(w, g), _dot(w, dg) + g_at_u * du


class Swing(NamedTuple):
    """The first swing, release (theta = 0) to turning point ``th_max``, in u with theta = th_max sin^2(pi u / 2):
    ``g`` holds dt/du at the Chebyshev nodes; t(u) is its exact Chebyshev integral (exponentially accurate: the
    substitution removes the 1/sqrt singularities of dt/dtheta at both ends)."""

    th_max: object
    g: object

    def time_at_u(self, u):
        return _time_of_u(u, self.g)

    @property
    def t_turn(self):
        """Time of the turning point [s] (half a period without dissipation)."""
        return self.time_at_u(jnp.asarray(1.0))

    def time_at_heading(self, theta):
        """t [s] at heading theta <= th_max."""
        r = jnp.clip(theta / self.th_max, 0.0, 1.0)
        return self.time_at_u(jnp.arcsin(jnp.sqrt(r)) * 2 / jnp.pi)

    def heading_at_time(self, T, n_newton=4):
        """Heading [rad] at time T during the swing (T >= t_turn gives th_max); IFT-differentiable.

        A bracket from 33 equispaced samples of t(u) (one small matrix product), linear interpolation, then
        Newton steps on t(u) = T with dt/du from its own series; the last step carries the IFT derivative."""
        t_turn = self.t_turn
        Tc = jnp.minimum(T, t_turn)
        u_sg, g_u = self._u_at_time(Tc, n_newton)
        u = u_sg - (self.time_at_u(u_sg) - Tc) / g_u  # IFT: du/dp = -(dt/dp) / (dt/du)
        theta = self.th_max * jnp.sin(0.5 * jnp.pi * u) ** 2
        return jnp.where(T >= t_turn, self.th_max, theta)

    def _u_at_time(self, Tc, n_newton=4):
        """(u with t(u) = Tc after ``n_newton`` derivative-free Newton steps, dt/du there), both without
        derivatives; Tc <= t_turn."""
        sg = lax.stop_gradient
        g = sg(self.g)
        Tc = sg(Tc)
        t_grid = jnp.asarray(_VG @ _T_COEF) @ g
        k = jnp.clip(jnp.sum(t_grid < Tc) - 1, 0, _NG - 2)
        t0, t1 = t_grid[k], t_grid[k + 1]
        u0 = _UG[0] + (k + jnp.where(t1 > t0, (Tc - t0) / jnp.where(t1 > t0, t1 - t0, 1.0), 0.0)) / (_NG - 1)
        t_coef = jnp.asarray(_T_COEF) @ g  # series of t(u) and dt/du, without derivatives, for the iterations
        g_coef = jnp.asarray(_TO_COEF) @ g

        def newton(_, u):
            fu = _clenshaw(t_coef, u) - Tc
            return jnp.clip(u - fu / _clenshaw(g_coef, u), 0.0, 1.0)

        u = sg(lax.fori_loop(0, n_newton, newton, u0))
        return u, _clenshaw(g_coef, u)


def _nodes(th_max):
    """(theta at the Chebyshev nodes, s, c) of the substitution theta = th_max sin^2(pi u / 2), s = sin, c = cos."""
    u = jnp.asarray(_UC)
    s, c = jnp.sin(0.5 * jnp.pi * u), jnp.cos(0.5 * jnp.pi * u)
    return th_max * s**2, s, c


def _swing_of(th_max, w_nodes) -> Swing:
    _, s, c = _nodes(th_max)
    return Swing(th_max, th_max * jnp.pi * s * c / jnp.sqrt(jnp.maximum(w_nodes, 1e-300)))


def swing(w_fn, th_max) -> Swing:
    """Build the :class:`Swing` of theta'^2 = w(theta) up to its turning point ``th_max`` (20 evaluations of w)."""
    return _swing_of(th_max, jax.vmap(w_fn)(_nodes(th_max)[0]))


class SwingModel(NamedTuple):
    """theta'^2 = w(theta; c) of a first swing as a function of a coefficient vector c (m,), for
    :func:`swing_times`, in closed form: ``terms(theta, c)`` = (w [1/s^2], the pieces w was made of) and
    ``partials(theta, c, w, pieces)`` = (dw/dc (m,), dw/dtheta) from them, and ``partials_dot(H, thetas, c, w,
    pieces)`` = (sum_i H_ki dw(theta_i)/dc (K, m), dw/dtheta at each theta_i) for K weight vectors over n nodes --
    the rule reuses the primal's transcendentals at the 20 nodes and never forms the 20 x m matrix of partials.
    Hashable (three functions): a static argument."""

    terms: Callable
    partials: Callable
    partials_dot: Callable

    def value(self, theta, c):
        return self.terms(theta, c)[0]


def swing_times(model: SwingModel, c, T):
    """(theta_max, t at the heading min(pi/2, theta_max), heading at time T) [rad, s, rad] of theta'^2 = w(theta; c):
    :func:`theta_max`, :func:`swing`, :meth:`Swing.time_at_heading` and :meth:`Swing.heading_at_time`.

    Its derivative rule is written by hand from the closed-form sensitivities of the quadrature and of the two
    implicit roots, and contracted on the primal side into one 3 x (m + 1) matrix per row: k tangents (a Jacobian
    of k parameters) then cost one small matrix product each instead of k passes through the 20 nodes, the
    Newton roots and the series. AD of the same computation (:func:`pdm.core.derivatives.plain_ad`) is its test
    oracle (tests/test_gradients.py)."""
    if plain_ad_active():
        return _swing_times(model, c, T)[0]
    return _swing_times_rule(model, c, T)


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _swing_times_rule(model: SwingModel, c, T):
    return _swing_times(model, c, T)[0]


def _swing_times(model: SwingModel, c, T):
    def w(theta):
        return model.value(theta, c)

    th_max = theta_max(w)
    nodes = _nodes(th_max)[0]
    w_nodes, pieces = jax.vmap(lambda th: model.terms(th, c))(nodes)
    sw = _swing_of(th_max, w_nodes)
    quarter = jnp.minimum(0.5 * jnp.pi, th_max)
    t_q = sw.time_at_heading(quarter)
    t_turn = sw.t_turn
    Tc = jnp.minimum(T, t_turn)
    u_sg, g_u = sw._u_at_time(Tc)
    u = u_sg - (sw.time_at_u(u_sg) - Tc) / g_u
    th_T = jnp.where(T >= t_turn, th_max, th_max * jnp.sin(0.5 * jnp.pi * u) ** 2)
    return (th_max, t_q, th_T), (sw, quarter, t_turn, u_sg, g_u, u, nodes, w_nodes, pieces)


@_swing_times_rule.defjvp
def _swing_times_jvp(model, primals, tangents):
    c, T = primals
    dc, dT = tangents
    (th_max, t_q, th_T), (sw, quarter, t_turn, u_sg, g_u, u, nodes, w_nodes, pieces) = _swing_times(model, c, T)
    g = sw.g
    # the turning point: w(theta_max; c) = 0, so d theta_max / dc = -(dw/dc) / (dw/dtheta) there
    wc_max, wth_max = model.partials(th_max, c, *model.terms(th_max, c))
    dthm = -wc_max / wth_max  # (m,)
    # The nodes theta_i = theta_max s_i^2 move with theta_max; g_i = theta_max pi s_i c_i / sqrt(w_i), so
    #   dg_i/dc = g_i (d theta_max/dc) / theta_max - g_i / (2 w_i) (dw_i/dc + dw_i/dtheta s_i^2 d theta_max/dc),
    # and every use is a weighted sum a . dg over the nodes (a: the quadrature weights of t(u_q), t(1), t(u)):
    #   a . dg = (a . g / theta_max - sum_i h_i dw_i/dtheta s_i^2) d theta_max/dc - sum_i h_i dw_i/dc,
    # h = a g / (2 w). The partials come contracted with h from the primal's pieces at the nodes (no second
    # evaluation of their transcendentals, no 20 x m matrix: under vmap such per-row matrices are what XLA's CPU
    # backend runs slowest, benchmarks/README.md, issue 30).
    s2 = nodes / th_max
    wi = jnp.maximum(w_nodes, 1e-300)
    t_coef = jnp.asarray(_T_COEF)
    # t at the quarter heading: u_q = (2 / pi) arcsin(sqrt(r)), r = quarter / theta_max
    r = jnp.clip(quarter / th_max, 0.0, 1.0)
    uq = jnp.arcsin(jnp.sqrt(r)) * 2 / jnp.pi
    A = jnp.stack([_basis(uq, _NC + 1), jnp.ones(_NC + 1), _basis(u_sg, _NC + 1)]) @ t_coef  # (3, NC); T_k(1) = 1
    Hw = A * (g / (2 * wi))
    Wc, wthi = model.partials_dot(Hw, nodes, c, w_nodes, pieces)  # (3, m), (NC,)
    coef = jnp.sum(A * g, axis=-1) / th_max - jnp.sum(Hw * (wthi * s2), axis=-1)  # (3,)
    aD = coef[:, None] * dthm[None, :] - Wc  # rows: d t(u_q)|_u, d t(1), d t(u_sg)|_u  w.r.t. c
    dquarter = jnp.where(th_max < 0.5 * jnp.pi, 1.0, 0.0) * dthm
    inside = (r > 0) & (r < 1)
    du_dr = jnp.where(inside, 1.0 / (jnp.pi * jnp.sqrt(jnp.where(inside, r * (1 - r), 1.0))), 0.0)
    dr = (dquarter * th_max - quarter * dthm) / th_max**2
    gq = _dot(_basis(uq, _NC) @ jnp.asarray(_TO_COEF), g)
    dtq = aD[0] + gq * du_dr * dr
    # the heading at T: t(u) = min(T, t_turn), so du = (dTc - dt(u)|_u) / (dt/du), theta = theta_max sin^2(pi u / 2)
    before = T < t_turn
    du_c = (jnp.where(before, 0.0, 1.0) * aD[1] - aD[2]) / g_u
    du_T = jnp.where(before, 1.0, 0.0) / g_u
    sn, cs = jnp.sin(0.5 * jnp.pi * u), jnp.cos(0.5 * jnp.pi * u)
    dthT_c = jnp.where(T >= t_turn, dthm, sn**2 * dthm + th_max * jnp.pi * sn * cs * du_c)
    dthT_T = jnp.where(T >= t_turn, 0.0, th_max * jnp.pi * sn * cs * du_T)
    return (th_max, t_q, th_T), (_dot(dthm, dc), _dot(dtq, dc), _dot(dthT_c, dc) + dthT_T * dT)


def integrate(accel_fn, duration, n_frames: int, substeps: int, theta0=0.0):
    """Fixed-step RK4 of theta'' = accel_fn(theta, theta') from rest at theta = ``theta0`` (0: the paper's release).

    Returns (t, theta, theta_dot), each of shape (n_frames,), sampled uniformly over [0, duration].
    """
    dt = duration / ((n_frames - 1) * substeps)

    def rhs(y):
        return jnp.stack([y[1], accel_fn(y[0], y[1])])

    def step(y, _):
        return rk4_step(rhs, y, dt), None

    def frame(y, _):
        y, _ = lax.scan(step, y, None, length=substeps)
        return y, y

    y0 = jnp.stack(
        [jnp.asarray(theta0, dtype=jnp.result_type(duration, float)), jnp.zeros((), jnp.result_type(duration, float))]
    )
    _, ys = lax.scan(frame, y0, None, length=n_frames - 1)
    ys = jnp.concatenate([y0[None], ys], axis=0)
    t = jnp.linspace(0.0, 1.0, n_frames) * duration
    return t, ys[:, 0], ys[:, 1]


def hermite_interp(t_grid, x, v, times):
    """Cubic Hermite interpolation of x(t) with derivative v(t) on a uniform grid; O(h^4) accurate."""
    h = t_grid[1] - t_grid[0]
    times = jnp.clip(times, t_grid[0], t_grid[-1])
    i = jnp.clip(jnp.floor((times - t_grid[0]) / h).astype(int), 0, t_grid.shape[0] - 2)
    s = (times - t_grid[i]) / h
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return h00 * x[i] + h10 * h * v[i] + h01 * x[i + 1] + h11 * h * v[i + 1]

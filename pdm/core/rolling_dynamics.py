"""The rigid rolling object's equation of motion and contact forces (the maths of :mod:`pdm.models.rolling`),
in core so that every model that needs the rigid reference -- the penalty model's release state, the
``window_limited`` reference of the twin and the penalty model -- shares it without importing another model.

Kinematics. Both contact points have zero velocity, so the instantaneous axis is the line through them. It lies on
the surface and contains the point A where the axle's line meets the surface; A is on the axle (body-fixed) and on
the surface, hence fixed: the object turns about the normal through A with one degree of freedom, its heading
theta, and angular velocity omega = -theta' cot(alpha) e1 (e1 along the axle's projection).

Dynamics. Kinetic energy T = J theta'^2 / 2 with J = cos^2(alpha) (I_a cot^2(alpha) + I_t) (I_a axial, I_t
transverse about A); potential V = -M g sin(beta) d_G sin(theta). Equation of motion (theta' >= 0):

    J theta'' = G cos(theta) - C (H0 + H1 sin(theta) + H2 theta'^2),

G = M g sin(beta) d_G, C = c_rr cos(alpha), and sum_i rho_i N_i = H0 + H1 sin(theta) + H2 theta'^2 from the moment
balance. With w = theta'^2 this is linear, dw/dtheta = P(theta) - q w, and integrates in closed form; without
rolling resistance it is the energy integral w = 2 G sin(theta) / J (the exact counterpart of the paper's (54)).
Contact forces follow from Newton-Euler in the heading frame (e1, e2, n) given theta, theta', theta''.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from . import metrics as _metrics
from . import motion as _motion
from .geometry import G0, TiltedGeometry, path_radius, tilted_geometry
from .params import Params
from .rigid import safe_sqrt

__all__ = [
    "ContactForces",
    "RollingDynamics",
    "contact_forces",
    "dynamics",
    "first_swing",
    "window",
    "window_reference",
]


class RollingDynamics(NamedTuple):
    geo: TiltedGeometry
    beta: object
    J: object  # effective moment of inertia for theta, kg m^2
    G: object  # gravity moment amplitude, N m
    C: object  # c_rr cos(alpha)
    H0: object
    H1: object
    H2: object
    I11: object
    I31: object
    cot_a: object

    def accel(self, theta, theta_dot, w=None):
        """theta'' [rad/s^2] for theta' >= 0 (pass w = theta'^2). For the time-stepped trajectory see
        :func:`trajectory`, which also handles the return swing."""
        w = theta_dot**2 if w is None else w
        return (self.G * jnp.cos(theta) - self.C * (self.H0 + self.H1 * jnp.sin(theta) + self.H2 * w)) / self.J

    def w(self, theta):
        """theta'^2 [1/s^2] as a function of heading during the first swing (closed form)."""
        return _w(theta, self.coefficients())

    def coefficients(self):
        """c = (J, G, C, H0, H1, H2), the coefficients of w(theta) (:data:`SWING`)."""
        return jnp.stack(jnp.broadcast_arrays(self.J, self.G, self.C, self.H0, self.H1, self.H2))

    def starts(self):
        """True when gravity overcomes rolling resistance at the release (G > C H0)."""
        return self.G > self.C * self.H0


def exp_integrals(q, phi):
    """The integrals of a swing under rolling resistance, from 0 to ``phi`` [rad] with the decay rate ``q``:
    i_c, i_s = int e^{-q (phi - s)} (cos s, sin s) ds and i_1 = int e^{-q (phi - s)} ds, as
    (i_c, i_s, i_1, e^{-q phi}, 1 + q^2, q phi, cos phi, sin phi). Shared by the first swing (:func:`_w_terms`)
    and every later half swing (:mod:`pdm.core.ending`)."""
    e = jnp.exp(-q * phi)
    den = 1 + q**2
    cp, sp = jnp.cos(phi), jnp.sin(phi)
    i_c = (q * cp + sp - q * e) / den
    i_s = (q * sp - cp + e) / den
    x = q * phi
    # (1 - e^{-x}) / x, with its series near 0 so that c_rr = 0 keeps exact gradients.
    small = jnp.abs(x) < 1e-6
    xs = jnp.where(small, 1.0, x)
    h = jnp.where(small, 1 - x / 2 + x**2 / 6, -jnp.expm1(-xs) / xs)
    return i_c, i_s, phi * h, e, den, x, cp, sp


def _w_terms(theta, c):
    """w(theta) with its pieces: the solution of dw/dtheta = (2 / J)(G cos - C (H0 + H1 sin + H2 w)), w(0) = 0,
    w = (2 / J)(G i_c - C H1 i_s - C H0 i_1) with q = 2 C H2 / J."""
    J, G, C, H0, H1, H2 = c[0], c[1], c[2], c[3], c[4], c[5]
    q = 2 * C * H2 / J
    i_c, i_s, i_1, e, den, x, cp, sp = exp_integrals(q, theta)
    w = (2 / J) * (G * i_c - C * H1 * i_s - C * H0 * i_1)
    return w, (q, e, den, i_c, i_s, i_1, x, cp, sp)


def _w(theta, c):
    return _w_terms(theta, c)[0]


#: h'(x) = sum_n a_n x^(n-1), a_n = n (-1)^n / (n + 1)!, n = 1..12, highest first for Horner's rule
_DH_SERIES = tuple(float(n * (-1) ** n / np.prod(np.arange(1.0, n + 2))) for n in range(12, 0, -1))


def _dh_dx(x, e):
    """h'(x) for h(x) = (1 - e^{-x}) / x, given e = e^{-x}: its Taylor series below |x| = 0.1 (12 terms by Horner's
    rule, truncation < 1e-22), where the closed form (e^{-x} (1 + x) - 1) / x^2 cancels."""
    small = jnp.abs(x) < 0.1
    closed = (e * (1 + x) - 1) / jnp.where(small, 1.0, x**2)
    series = jnp.full_like(x, _DH_SERIES[0])
    for a in _DH_SERIES[1:]:
        series = series * x + a
    return jnp.where(small, series, closed)


def _dw_dq_and_dtheta(theta, c, w, pieces):
    """(dw/dq, dw/dtheta) from the pieces of :func:`_w_terms` (no new transcendental): dw/dq from the derivatives
    of i_c, i_s, i_1, dw/dtheta from the equation of motion."""
    J, G, C, H0, H1, H2 = c[0], c[1], c[2], c[3], c[4], c[5]
    q, e, den, i_c, i_s, _i_1, x, ct, st = pieces
    di_c = (ct - e + q * theta * e - 2 * q * i_c) / den
    di_s = (st - theta * e - 2 * q * i_s) / den
    di_1 = theta**2 * _dh_dx(x, e)
    k = 2 / J
    return k * (G * di_c - C * H1 * di_s - C * H0 * di_1), k * (G * ct - C * (H0 + H1 * st + H2 * w))


def _dw_dc(c, q, w, dw_dq, i_c, i_s, i_1):
    """dw/dc (..., 6): linear in (w, dw/dq, i_c, i_s, i_1), so the same line gives one heading's partials from its
    values and a weighted sum of partials over headings from the same weighted sums."""
    J, C, H0, H1, H2 = c[0], c[2], c[3], c[4], c[5]
    k = 2 / J
    return jnp.stack(
        [
            -w / J - dw_dq * q / J,  # J (directly and through q)
            k * i_c,  # G
            k * (-H1 * i_s - H0 * i_1) + dw_dq * 2 * H2 / J,  # C (directly and through q)
            -k * C * i_1,  # H0
            -k * C * i_s,  # H1
            dw_dq * 2 * C / J,  # H2
        ],
        axis=-1,
    )


def _w_partials_of(theta, c, w, pieces):
    """(dw/dc (6,), dw/dtheta) of :func:`_w` in closed form from the pieces of :func:`_w_terms`."""
    q, _e, _den, i_c, i_s, i_1 = pieces[:6]
    dw_dq, dw_dtheta = _dw_dq_and_dtheta(theta, c, w, pieces)
    return _dw_dc(c, q, w, dw_dq, i_c, i_s, i_1), dw_dtheta


def _w_partials_dot(H, theta, c, w, pieces):
    """(sum_i H_ki dw(theta_i)/dc (K, 6), dw/dtheta at every theta_i (n,)) from the pieces of :func:`_w_terms` at
    n headings theta (n,) and K weight vectors H (K, n): the partials contracted with the weights without forming
    the n x 6 matrix -- :func:`_dw_dc` of five node sums."""
    q, _e, _den, i_c, i_s, i_1 = pieces[:6]
    dw_dq, dw_dtheta = _dw_dq_and_dtheta(theta, c, w, pieces)
    sums = [jnp.sum(H * v, axis=-1) for v in (w, dw_dq, i_c, i_s, i_1)]
    return _dw_dc(c, q[0], *sums), dw_dtheta  # q is the same at every node


def _w_partials(theta, c):
    """(dw/dc (6,), dw/dtheta) of :func:`_w` in closed form."""
    return _w_partials_of(theta, c, *_w_terms(theta, c))


#: w(theta; J, G, C, H0, H1, H2) of the first swing with its closed-form partials (:func:`pdm.core.motion.swing_times`).
SWING = _motion.SwingModel(_w_terms, _w_partials_of, _w_partials_dot)


def dynamics(p: Params) -> RollingDynamics:
    """Coefficients of the equation of motion for one parameter set."""
    geo = tilted_geometry(p.object)
    beta = p.platform.slope
    ca, sa = jnp.cos(geo.alpha), jnp.sin(geo.alpha)
    cot_a = ca / sa
    I11 = geo.I_a * ca**2 + geo.I_t * sa**2  # about e1, through A
    I31 = (geo.I_a - geo.I_t) * ca * sa
    J = ca**2 * (geo.I_a * cot_a**2 + geo.I_t)
    Mg = geo.M * G0
    G = Mg * jnp.sin(beta) * geo.d_G
    C = p.contact.rolling_resistance * ca
    H0 = Mg * geo.d_G * jnp.cos(beta)
    H1 = Mg * geo.z_G * jnp.sin(beta)
    H2 = geo.I_t * cot_a + I31 * cot_a**2
    return RollingDynamics(geo, beta, J, G, C, H0, H1, H2, I11, I31, cot_a)


class ContactForces(NamedTuple):
    N_s: object  # normal forces, N
    N_b: object
    f2_s: object  # friction along the direction of travel e2, N
    f2_b: object
    F1: object  # sum of the lateral friction components (along the contact line e1), N
    mu_s: object  # required friction coefficient |f|/N of each wheel with the least-friction lateral split
    mu_b: object

    @property
    def mu(self):
        return jnp.maximum(self.mu_s, self.mu_b)


def contact_forces(d: RollingDynamics, theta, theta_dot, theta_ddot, w=None) -> ContactForces:
    """Newton-Euler in the heading frame for the prescribed rolling motion (forces of the surface on the body).

    Force: N_s + N_b = M g cos(beta); f2_s + f2_b = M d_G theta'' - M g sin(beta) cos(theta);
    F1 = -M g sin(beta) sin(theta) - M d_G theta'^2. Moments about A: e2 gives sum rho_i N_i, n gives
    sum rho_i f2_i = -I31 cot(alpha) theta'' - M g d_G sin(beta) cos(theta).
    """
    geo, beta = d.geo, d.beta
    Mg = geo.M * G0
    w = theta_dot**2 if w is None else w
    rho_s, rho_b = geo.rho_s, geo.rho_b
    n_sum = Mg * jnp.cos(beta)
    rn_sum = d.H0 + d.H1 * jnp.sin(theta) + d.H2 * w
    N_b = (rn_sum - rho_s * n_sum) / (rho_b - rho_s)
    N_s = n_sum - N_b
    f_sum = geo.M * geo.d_G * theta_ddot - Mg * jnp.sin(beta) * jnp.cos(theta)
    rf_sum = -d.I31 * d.cot_a * theta_ddot - Mg * geo.d_G * jnp.sin(beta) * jnp.cos(theta)
    f2_b = (rf_sum - rho_s * f_sum) / (rho_b - rho_s)
    f2_s = f_sum - f2_b
    F1 = -Mg * jnp.sin(beta) * jnp.sin(theta) - geo.M * geo.d_G * w
    mu_s, mu_b = _least_friction_split(f2_s, f2_b, F1, N_s, N_b)
    return ContactForces(N_s, N_b, f2_s, f2_b, F1, mu_s, mu_b)


def _least_friction_split(a, c, F1, N_s, N_b):
    """min over x of max(|(x, a)| / N_s, |(F1 - x, c)| / N_b): the lateral force x on the small wheel that needs the
    least friction. Returns each wheel's ratio at that split (inf where a wheel has lifted off)."""
    lifted = (N_s <= 0) | (N_b <= 0)
    Ns = jnp.where(lifted, 1.0, N_s)
    Nb = jnp.where(lifted, 1.0, N_b)

    def g1(x):
        return safe_sqrt(x**2 + a**2) / Ns

    def g2(x):
        return safe_sqrt((F1 - x) ** 2 + c**2) / Nb

    # Crossing g1 = g2: (Nb^2 - Ns^2) x^2 + 2 Ns^2 F1 x + Nb^2 a^2 - Ns^2 (F1^2 + c^2) = 0.
    A2 = Nb**2 - Ns**2
    B = 2 * Ns**2 * F1
    C0 = Nb**2 * a**2 - Ns**2 * (F1**2 + c**2)
    disc = safe_sqrt(B**2 - 4 * A2 * C0)
    # Stable root choice (no cancellation), then pick the one inside [min(0,F1), max(0,F1)].
    sgnB = jnp.where(B >= 0, 1.0, -1.0)
    qq = -0.5 * (B + sgnB * disc)
    qq_safe = jnp.where(qq == 0, 1.0, qq)
    A2_safe = jnp.where(A2 == 0, 1.0, A2)
    r1 = jnp.where(A2 == 0, -C0 / jnp.where(B == 0, 1.0, B), qq / A2_safe)
    r2 = C0 / qq_safe
    lo, hi = jnp.minimum(0.0, F1), jnp.maximum(0.0, F1)
    inside1 = (r1 >= lo - 1e-15) & (r1 <= hi + 1e-15)
    x_cross = jnp.clip(jnp.where(inside1, r1, r2), lo, hi)
    case_a = g1(0.0) >= g2(0.0)
    case_b = g2(F1) >= g1(F1)
    x = jnp.where(case_a, 0.0, jnp.where(case_b, F1, x_cross))
    mu_s = jnp.where(lifted, jnp.inf, g1(x))
    mu_b = jnp.where(lifted, jnp.inf, g2(x))
    return mu_s, mu_b


def first_swing(p: Params, d: RollingDynamics):
    """(R, the turning point theta_max, the time t at the heading min(pi/2, theta_max), the heading at the end of
    ``simulation.duration``) -- shared by the metrics and the window reference. The three swing quantities come
    from :func:`pdm.core.motion.swing_times`, whose derivatives are its closed-form rule (not AD through the
    quadrature's nodes and the Newton roots)."""
    R = path_radius(p.object)
    th_max, t_q, th_peak = _motion.swing_times(SWING, d.coefficients(), jnp.asarray(p.simulation.duration, float))
    return R, th_max, t_q, th_peak


def window(d: RollingDynamics, R, th_max, th_peak):
    """(R_max over the run, R_max over the first half turn) [m]; R for an object that does not start."""
    starts = d.starts()
    r_win = _metrics.circle_distance_from_P(R, d.geo.u_s, th_peak)
    r_half = _metrics.circle_distance_from_P(R, d.geo.u_s, jnp.minimum(th_max, jnp.pi))
    return jnp.where(starts, r_win, R), jnp.where(starts, r_half, R)


def window_reference(p: Params):
    """(R_max over ``simulation.duration``, R_max over the first half turn) [m] of the rigid rolling model: the
    reference by which every model's ``window_limited`` flag is judged (:func:`pdm.core.metrics.make`)."""
    d = dynamics(p)
    R, th_max, _, th_peak = first_swing(p, d)
    return window(d, R, th_max, th_peak)

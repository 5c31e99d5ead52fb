"""An independent reference for the rolling vehicle (tests/test_vehicle.py): NumPy + SciPy, no pdm maths.

The body is rebuilt from the raw numbers as rigid parts, each with its mass, its CoG and its inertia tensor about
the CoG in the surface frame at the release, and its angular velocity per unit theta' (the chassis turns about the
normal n; axle assembly k turns with the chassis and spins about its axis a_k by psi_k = -theta / sin(alpha_k)).
At every heading the parts are moved by explicit rotation matrices (chassis turn, then the spin), and

    T = theta'^2 / 2 * J(theta),  J = sum m |c x r_G|^2 + c . I_G c   (Koenig, v_G = omega x r_G),
    V = -sum m g . r_G,  g = g0 (0, sin(beta), -cos(beta)) in the surface frame,

and Lagrange's equation theta'' = (-V' - J' theta'^2 / 2) / J (J' and V' by central differences) is integrated by
SciPy's DOP853. The pure-rolling claim (every contact point at rest) is checked on the way.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

G0 = 9.80665


def _rot(axis, angle):
    """Rodrigues' rotation matrix about a unit axis."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _cylinder_inertia(m, r, length, axis):
    axis = np.asarray(axis, float)
    P = np.outer(axis, axis)
    return 0.5 * m * r**2 * P + m * (3 * r**2 + length**2) / 12 * (np.eye(3) - P)


class Body:
    """``axles``: list of (phi, alpha); ``wheels``: list of (r, b, s, density, axle); ``collars``: list of
    (m, s, r, length, axle); ``payloads``: list of (m, cog (3,), inertia about cog (3, 3))."""

    def __init__(self, axles, wheels, collars=(), payloads=()):
        self.parts = []  # (m, cog, I_G, axle index or None)
        self.dirs = []
        for phi, alpha in axles:
            self.dirs.append(np.array([np.cos(alpha) * np.cos(phi), np.cos(alpha) * np.sin(phi), np.sin(alpha)]))
        self.alphas = [alpha for _, alpha in axles]
        for r, b, s, rho, k in wheels:
            m = rho * np.pi * r**2 * b
            a = self.dirs[k]
            self.parts.append((m, s * a, _cylinder_inertia(m, r, b, a), k))
        for m, s, r, length, k in collars:
            a = self.dirs[k]
            self.parts.append((m, s * a, _cylinder_inertia(m, r, length, a), k))
        for m, cog, inertia in payloads:
            self.parts.append((m, np.asarray(cog, float), np.asarray(inertia, float), None))
        self.wheels = wheels

    def _pose(self, theta, k):
        """Rotation of a part of axle k (None: the chassis) at heading theta."""
        Rz = _rot([0, 0, 1], theta)
        if k is None:
            return Rz
        return Rz @ _rot(self.dirs[k], -theta / np.sin(self.alphas[k]))

    def _rate(self, theta, k):
        """omega / theta' of a part at heading theta (surface frame)."""
        n = np.array([0.0, 0.0, 1.0])
        if k is None:
            return n
        return n - (_rot([0, 0, 1], theta) @ self.dirs[k]) / np.sin(self.alphas[k])

    def J(self, theta):
        out = 0.0
        for m, cog, I_G, k in self.parts:
            Rm = self._pose(theta, k)
            r = Rm @ cog
            I = Rm @ I_G @ Rm.T
            c = self._rate(theta, k)
            out += m * np.dot(np.cross(c, r), np.cross(c, r)) + c @ I @ c
        return out

    def V(self, theta, beta):
        g = G0 * np.array([0.0, np.sin(beta), -np.cos(beta)])
        return -sum(m * g @ (self._pose(theta, k) @ cog) for m, cog, _, k in self.parts)

    def contact_speeds(self):
        """Speed per unit theta' of every wheel's contact point (the lowest point of its rim nearer A), and its
        height: both 0 for a compatible body."""
        out = []
        for r, b, s, _, k in self.wheels:
            a = self.dirs[k]
            up = np.array([0.0, 0.0, 1.0]) - a[2] * a
            up /= np.linalg.norm(up)
            p = (s - b / 2) * a - r * up
            out.append((np.linalg.norm(np.cross(self._rate(0.0, k), p)), p[2]))
        return np.array(out)

    def solve(self, beta, duration, rtol=1e-11, atol=1e-13, h=1e-6):
        def rhs(t, y):
            th, thd = y
            dV = (self.V(th + h, beta) - self.V(th - h, beta)) / (2 * h)
            dJ = (self.J(th + h) - self.J(th - h)) / (2 * h)
            return [thd, (-dV - 0.5 * dJ * thd**2) / self.J(th)]

        quarter = lambda t, y: y[0] - np.pi / 2  # noqa: E731
        quarter.terminal = False
        turn = lambda t, y: y[1] if t > 0 else 1.0  # noqa: E731
        turn.direction = -1
        sol = solve_ivp(
            rhs,
            (0.0, duration),
            [0.0, 0.0],
            method="DOP853",
            rtol=rtol,
            atol=atol,
            events=[quarter, turn],
            dense_output=True,
        )
        return sol

    def ref_distance_from_P(self, theta, i):
        """The eq. (7) radius of wheel i and its centre's distance from P at headings ``theta`` (P: on the line
        from the centre's start to A, at R from the start)."""
        _, b, s, _, k = self.wheels[i]
        a = self.dirs[k]
        u = s * np.hypot(a[0], a[1])
        R = (s - b / 2) * np.hypot(a[0], a[1])
        start = s * a[:2]
        P = start * (1 - R / u)
        pts = np.stack([(_rot([0, 0, 1], th) @ (s * a))[:2] for th in np.atleast_1d(theta)])
        return R, np.linalg.norm(pts - P, axis=1)


def moment_residual(body, beta, theta, theta_dot, theta_ddot, points, loads, h=1e-6):
    """Newton-Euler about A in the surface frame with the oracle's own moment of momentum
    H = sum m r_G x (omega x r_G) + I_G(theta) omega of the rotated parts (dH/dt = dH/dtheta theta' + H(theta, 1)
    theta'', H linear in theta'): sum p_i x N_i n + r_G x M g - dH/dt and sum N_i - M g cos(beta), for the loads
    ``loads`` at the chassis-frame contact ``points`` (n, 3). Returns (moment residual (3,), force residual)."""

    def H(th, thd):
        out = np.zeros(3)
        for m, cog, I_G, k in body.parts:
            Rm = body._pose(th, k)
            r = Rm @ cog
            om = body._rate(th, k) * thd
            out += m * np.cross(r, np.cross(om, r)) + (Rm @ I_G @ Rm.T) @ om
        return out

    dH = (H(theta + h, theta_dot) - H(theta - h, theta_dot)) / (2 * h) * theta_dot + H(theta, 1.0) * theta_ddot
    g = G0 * np.array([0.0, np.sin(beta), -np.cos(beta)])
    Rz = _rot([0, 0, 1], theta)
    n = np.array([0.0, 0.0, 1.0])
    moment = sum(np.cross(Rz @ p, N * n) for p, N in zip(points, loads))
    M = sum(m for m, *_ in body.parts)
    rG = sum(m * (body._pose(theta, k) @ cog) for m, cog, _, k in body.parts)
    moment = moment + np.cross(rG, g)
    return moment - dH, sum(loads) - M * G0 * np.cos(beta)

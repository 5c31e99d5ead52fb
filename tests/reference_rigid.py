"""Brute-force reference simulation of a rigid two-wheel object rolling on an incline.

Independent numpy/scipy implementation (no jax, no reduced/analytical model) used
by the tests to check the analytical model.

System
------
Two solid, sharp-edged coaxial cylinders ("wheels", radii ``r_small < r_big``,
common width ``b``, density ``rho``, mass ``rho*pi*r**2*b`` each) joined by an
optional axle (thin solid cylinder of radius ``axle_radius`` and mass
``axle_mass`` spanning the inner face centres). The body rolls without slip on a
plane inclined by ``beta``.

Conventions
-----------
* Surface frame: x horizontal across the slope, y DOWN the slope (in the plane),
  z the plane normal. Gravity: ``g*(0, sin(beta), -cos(beta))``.
* ``axle_length`` = L0 = projection ON THE SURFACE of the distance D between the
  two wheel centres: ``L0 = D*cos(alpha)``.
* Body axis unit vector e points from the small to the big wheel; it rises by
  alpha above the plane. The lowest rim point of a wheel with centre c and
  radius r on the rim circle at axial offset s is ``c + s*e - r*w`` with
  ``w = unit(z - (z.e) e)``; with e_z > 0 the lower rim of BOTH wheels is the one
  at ``s = -b/2`` (the face towards the small-wheel side: the outer face of the
  small wheel, the inner face of the big wheel). Both contacts at z = 0 give
  ``D*sin(alpha) = (r_big - r_small)*cos(alpha)``, i.e. ``tan(alpha) = Delta/D``
  and, with L0: ``L0*sin(alpha) = Delta*cos(alpha)**2``.
* Initial state: at rest, axle projection along +x, small-wheel centre
  projection at x = y = 0, both wheels touching.
* heading = unwrapped atan2(e_y, e_x) of the axle projection (small -> big). It
  increases from 0 as the object rolls down (checked numerically).
* Contact forces are the forces exerted BY the plane ON the body. ``N`` is the
  z-component; with l = unit surface projection of (big contact - small
  contact), ``f_roll = F.(z x l)`` (initially +y, down-slope) and the lateral
  component is ``F.l``.

Method
------
Full 6-DOF rigid body: state = (CoG position, unit quaternion body->surface,
CoG velocity, angular velocity in the surface frame). The body-fixed inertia
tensor is assembled from the cylinders (parallel-axis theorem about the CoG).
At each right-hand-side evaluation the geometric contact point p_i of each wheel
(the lowest rim point, which moves over the body as it rolls) is recomputed
from the current orientation. Rolling without slip = the material point of the
body at p_i has zero velocity: ``v + omega x (p_i - x) = 0`` (3 rows/wheel;
the z-row is exactly d/dt of the contact height by the envelope property of
the lowest point). Differentiating (with dp_i/dt computed analytically) gives
acceleration-level constraints, stabilised with Baumgarte terms
``+ 2k*(contact velocity) + k^2*(contact height) z``. Newton-Euler equations
plus these constraints are solved at every evaluation for the accelerations and
the two contact force vectors (6 unknowns).

Static indeterminacy: the two contacts constrain the body to rotate about the
contact line; the constraint Jacobian has rank 5, and an equal-and-opposite pair
of forces along the contact line does no work and produces no net force or
torque. The split of the LATERAL (along-line) friction between the wheels is
therefore indeterminate; we take the least-norm solution (which gives each wheel
half of the sum), computed exactly by removing the known null vector
``[l, -l]``. The accelerations, both normal forces, both rolling-direction
friction forces and the SUM of the lateral forces are uniquely determined.

Integration: scipy.integrate.solve_ivp (DOP853 by default, rtol 1e-10,
atol 1e-12). ``t_quarter_reference`` uses a terminal event on
heading = pi/2 (root located by scipy's brentq on the dense output).

Assumptions: ideal rigid bodies, point contacts on sharp rim edges, no rolling
resistance, no slip, no bouncing (normal forces are not checked for sign in the
dynamics, but are reported), massless axle unless ``axle_mass`` is given.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["build_body", "simulate_reference", "t_quarter_reference"]

_ZHAT = np.array([0.0, 0.0, 1.0])


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _quat_to_R(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat_mul(p, q):
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ]
    )


def build_body(r_small, r_big, width, axle_length, density, *, axle_mass=0.0, axle_radius=0.0015):
    """Mass properties and geometry. Body frame: origin at CoG, x along the axis (small->big)."""
    b = float(width)
    delta = float(r_big) - float(r_small)
    if delta <= 0:
        raise ValueError("need r_big > r_small")
    L0 = float(axle_length)
    # L0*sin(a) = delta*cos(a)^2 = delta*(1 - sin^2 a)  ->  delta s^2 + L0 s - delta = 0
    s = (-L0 + np.sqrt(L0 * L0 + 4 * delta * delta)) / (2 * delta)
    alpha = float(np.arcsin(s))
    D = L0 / np.cos(alpha)  # true centre distance along the axis
    m_s = density * np.pi * r_small**2 * b
    m_b = density * np.pi * r_big**2 * b
    m_a = float(axle_mass)
    la = D - b  # axle length between inner face centres
    m = m_s + m_b + m_a
    s_cog = (m_b * D + m_a * D / 2) / m  # CoG along axis, measured from small centre
    xs, xb, xa = -s_cog, D - s_cog, D / 2 - s_cog
    I_ax = 0.5 * (m_s * r_small**2 + m_b * r_big**2 + m_a * axle_radius**2)
    I_tr = (
        m_s * (3 * r_small**2 + b * b) / 12
        + m_s * xs**2
        + m_b * (3 * r_big**2 + b * b) / 12
        + m_b * xb**2
        + m_a * (3 * axle_radius**2 + la * la) / 12
        + m_a * xa**2
    )
    return dict(
        m=m,
        m_small=m_s,
        m_big=m_b,
        m_axle=m_a,
        alpha=alpha,
        D=D,
        L0=L0,
        b=b,
        r=(float(r_small), float(r_big)),
        s_cog=s_cog,
        c_body=(np.array([xs, 0.0, 0.0]), np.array([xb, 0.0, 0.0])),
        I_body=np.diag([I_ax, I_tr, I_tr]),
        I_ax=I_ax,
        I_tr=I_tr,
    )


class _Model:
    def __init__(self, body, slope, g, k_baum):
        self.B = body
        self.m = body["m"]
        self.gvec = g * np.array([0.0, np.sin(slope), -np.cos(slope)])
        self.k = float(k_baum)
        self.Ib = body["I_body"]
        self.Ibinv = np.linalg.inv(self.Ib)

    # ------------------------------------------------------------------ geometry
    def initial_state(self):
        B = self.B
        a, b, rs = B["alpha"], B["b"], B["r"][0]
        e = np.array([np.cos(a), 0.0, np.sin(a)])
        c_small = np.array([0.0, 0.0, 0.5 * b * np.sin(a) + rs * np.cos(a)])
        x = c_small + B["s_cog"] * e
        # rotation about y by -alpha maps body x to e
        th = -a
        q = np.array([np.cos(th / 2), 0.0, np.sin(th / 2), 0.0])
        return np.concatenate([x, q, np.zeros(3), np.zeros(3)])

    def kinematics(self, y):
        x, q, v, om = y[0:3], y[3:7], y[7:10], y[10:13]
        R = _quat_to_R(q)
        e = R[:, 0]
        ed = np.cross(om, e)
        u = _ZHAT - e[2] * e
        n = np.linalg.norm(u)
        w = u / n
        ud = -ed[2] * e - e[2] * ed
        wd = (ud - w * (w @ ud)) / n
        side = -0.5 * self.B["b"] if e[2] > 0 else 0.5 * self.B["b"]
        out = []
        for cb, r in zip(self.B["c_body"], self.B["r"]):
            c = x + R @ cb
            rim = c + side * e
            p = rim - r * w
            rel = p - x
            vmat = v + np.cross(om, rel)  # velocity of the body material point at contact
            pdot = v + np.cross(om, rim - x) - r * wd  # velocity of the geometric contact point
            out.append((c, p, rel, vmat, pdot))
        return x, q, v, om, R, e, out

    # --------------------------------------------------------------- dynamics
    def solve(self, y):
        x, q, v, om, R, e, cont = self.kinematics(y)
        m, k = self.m, self.k
        Iw = R @ self.Ib @ R.T
        Iwinv = R @ self.Ibinv @ R.T
        Minv = np.zeros((6, 6))
        Minv[:3, :3] = np.eye(3) / m
        Minv[3:, 3:] = Iwinv
        f = np.concatenate([m * self.gvec, -np.cross(om, Iw @ om)])
        J = np.zeros((6, 6))
        rhs = np.zeros(6)
        for i, (_c, p, rel, vmat, pdot) in enumerate(cont):
            J[3 * i : 3 * i + 3, :3] = np.eye(3)
            J[3 * i : 3 * i + 3, 3:] = -_skew(rel)
            stab = 2 * k * vmat + k * k * p[2] * _ZHAT
            rhs[3 * i : 3 * i + 3] = -np.cross(om, pdot - v) - stab
        A = J @ Minv @ J.T
        bvec = rhs - J @ (Minv @ f)
        # null vector of J^T: equal and opposite forces along the contact line
        l = cont[1][1] - cont[0][1]
        l = l / np.linalg.norm(l)
        nvec = np.concatenate([l, -l]) / np.sqrt(2.0)
        bproj = bvec - nvec * (nvec @ bvec)
        F = np.linalg.solve(A + np.outer(nvec, nvec), bproj)  # least-norm solution
        acc = Minv @ (f + J.T @ F)
        return acc, F[:3], F[3:], (x, q, v, om, R, e, cont)

    def rhs(self, t, y):
        acc, _, _, (_x, q, v, om, _R, _e, _cont) = self.solve(y)
        qd = 0.5 * _quat_mul(np.concatenate([[0.0], om]), q)
        qd -= 10.0 * (q @ q - 1.0) * q  # keep |q| = 1
        return np.concatenate([v, qd, acc])

    # -------------------------------------------------------------- diagnostics
    def diagnostics(self, y):
        _acc, Fs, Fb, (x, _q, v, om, R, e, cont) = self.solve(y)
        Iw = R @ self.Ib @ R.T
        energy = 0.5 * self.m * v @ v + 0.5 * om @ Iw @ om - self.m * self.gvec @ x
        ps, pb = cont[0][1], cont[1][1]
        ls = pb - ps
        ls = np.array([ls[0], ls[1], 0.0])
        ls /= np.linalg.norm(ls)
        roll_dir = np.cross(_ZHAT, ls)
        cerr = max(abs(ps[2]), abs(pb[2]), np.max(np.abs(cont[0][3])), np.max(np.abs(cont[1][3])))
        return dict(
            heading=np.arctan2(e[1], e[0]),
            small_center=cont[0][0],
            big_center=cont[1][0],
            cog=x.copy(),
            small_contact=ps,
            big_contact=pb,
            N_small=Fs[2],
            N_big=Fb[2],
            f_roll_small=Fs @ roll_dir,
            f_roll_big=Fb @ roll_dir,
            f_lat_small=Fs @ ls,
            f_lat_big=Fb @ ls,
            f_lateral_sum=(Fs + Fb) @ ls,
            energy=energy,
            constraint_error=cerr,
        )


def _make(r_small, r_big, width, axle_length, density, slope, axle_mass, axle_radius, g, k_baum):
    body = build_body(r_small, r_big, width, axle_length, density, axle_mass=axle_mass, axle_radius=axle_radius)
    return _Model(body, slope, g, k_baum)


def simulate_reference(
    r_small,
    r_big,
    width,
    axle_length,
    density,
    slope,
    t_end,
    *,
    axle_mass=0.0,
    axle_radius=0.0015,
    g=9.80665,
    n_out=400,
    rtol=1e-10,
    atol=1e-12,
    method="DOP853",
    k_baum=10.0,
) -> dict:
    """Integrate the constrained 6-DOF rigid body from rest. ``slope`` in radians.

    Returns arrays on ``t = linspace(0, t_end, n_out)`` (see module docstring for
    keys/conventions), plus scalars ``mass``, ``alpha`` and per-wheel least-norm
    lateral forces ``f_lat_small``/``f_lat_big``. ``constraint_error`` is the max
    over the output grid of |contact height| and |contact material-point velocity|.
    """
    M = _make(r_small, r_big, width, axle_length, density, slope, axle_mass, axle_radius, g, k_baum)
    y0 = M.initial_state()
    t = np.linspace(0.0, float(t_end), int(n_out))
    sol = solve_ivp(M.rhs, (0.0, float(t_end)), y0, method=method, t_eval=t, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(sol.message)
    rows = [M.diagnostics(sol.y[:, j]) for j in range(sol.y.shape[1])]
    out = {key: np.array([r[key] for r in rows]) for key in rows[0]}
    out["heading"] = np.unwrap(out["heading"])
    out["constraint_error"] = float(np.max(out["constraint_error"]))
    out["t"] = sol.t
    out["mass"] = M.m
    out["alpha"] = M.B["alpha"]
    out["nfev"] = sol.nfev
    return out


def t_quarter_reference(
    r_small,
    r_big,
    width,
    axle_length,
    density,
    slope,
    *,
    axle_mass=0.0,
    axle_radius=0.0015,
    g=9.80665,
    rtol=1e-10,
    atol=1e-12,
    method="DOP853",
    k_baum=10.0,
    t_max=1000.0,
) -> float:
    """Time at which the heading first reaches pi/2 (terminal solve_ivp event)."""
    M = _make(r_small, r_big, width, axle_length, density, slope, axle_mass, axle_radius, g, k_baum)

    def ev(t, y):
        R = _quat_to_R(y[3:7])
        return np.arctan2(R[1, 0], R[0, 0]) - 0.5 * np.pi

    ev.terminal = True
    ev.direction = 1.0
    sol = solve_ivp(M.rhs, (0.0, t_max), M.initial_state(), method=method, events=ev, rtol=rtol, atol=atol)
    if sol.status != 1 or len(sol.t_events[0]) == 0:
        raise RuntimeError("heading did not reach pi/2 before t_max")
    return float(sol.t_events[0][0])

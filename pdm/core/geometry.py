"""Derived quantities of one parameter set: masses, centre of gravity, path radius, inertia.

Two sets live here, both pure functions of an :class:`~pdm.ObjectParams` (vmap them for batches):

* the paper's (Sec. 3-4, Appendix A): wheel centres at heights r_ws and r_wb, L0 apart, axle massless —
  eqs. (7), (9), (13), (23)-(27) with the typos corrected (see ``docs/paper_corrections.md``);
* the exact tilted geometry used by the rolling model and the twin: the common axis of the two wheels is tilted by
  alpha so that each sharp-edged wheel of width b touches the surface at the lowest point of one rim circle
  (the small wheel at its outer edge, the big wheel at its inner edge); the axle line meets the surface at the
  apex A, the fixed point of pure rolling.

All lengths m, masses kg, inertias kg m^2.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from .params import ObjectParams

__all__ = [
    "PaperGeometry",
    "TiltedGeometry",
    "paper_geometry",
    "path_radius",
    "tilted_geometry",
    "wheel_masses",
]

G0 = 9.80665  # standard gravity, m/s^2


def wheel_masses(obj: ObjectParams):
    """(m_ws, m_wb): solid cylinders rho * pi * r^2 * b. Sec. 2."""
    m_s = obj.density * jnp.pi * obj.r_small**2 * obj.wheel_width
    m_b = obj.density * jnp.pi * obj.r_big**2 * obj.wheel_width
    return m_s, m_b


def path_radius(obj: ObjectParams):
    """R = r_ws L0 / (r_wb - r_ws), eq. (7): radius of the small wheel's predicted circle."""
    return obj.r_small * obj.axle_length / (obj.r_big - obj.r_small)


class PaperGeometry(NamedTuple):
    """The paper's derived quantities (scalars for one parameter set)."""

    m_s: object  # m_ws, kg
    m_b: object  # m_wb, kg
    M: object  # M' = m_ws + m_wb, kg (Sec. 2)
    x_bar: object  # eq. (9), m
    z_bar: object  # eq. (13), m
    R: object  # eq. (7), m
    I_X: object  # eq. (23) = (61), corrected first term m_wb r_wb^2
    I_Y: object  # eq. (24) = (67)
    I_Z: object  # eq. (25) = (71)
    I_XZ: object  # eq. (27) = (76)

    def inertia_matrix(self):
        """3x3 about the CoG in the path-based frame (Fig. 6), signs as printed in (50)."""
        z = jnp.zeros_like(self.I_X)
        return jnp.array([[self.I_X, z, -self.I_XZ], [z, self.I_Y, z], [-self.I_XZ, z, self.I_Z]])


def paper_geometry(obj: ObjectParams) -> PaperGeometry:
    """Eqs. (7), (9), (13), (23)-(27) for one object (axle mass neglected, as the paper does)."""
    m_s, m_b = wheel_masses(obj)
    M = m_s + m_b
    rs, rb, b, L0 = obj.r_small, obj.r_big, obj.wheel_width, obj.axle_length
    x_bar = m_b * L0 / M  # (9)
    z_bar = (m_s * rs + m_b * rb) / M  # (13)
    # (23): the printed first term (1/2)(m_ws r_wb^2 + ...) is a typo for m_wb r_wb^2 -- only then does (50)'s
    # I_X = 0.00099 kg m^2 follow from the paper's own numbers.
    I_X = 0.5 * (m_b * rb**2 + m_s * rs**2) + m_b * (rb - z_bar) ** 2 + m_s * (z_bar - rs) ** 2
    disc = (m_b * (3 * rb**2 + b**2) + m_s * (3 * rs**2 + b**2)) / 12.0
    I_Y = disc + m_b * ((L0 - x_bar) ** 2 + (rb - z_bar) ** 2) + m_s * (x_bar**2 + (z_bar - rs) ** 2)  # (24)
    I_Z = disc + m_b * (L0 - x_bar) ** 2 + m_s * x_bar**2  # (25)
    I_XZ = m_b * (L0 - x_bar) * (rb - z_bar) + m_s * x_bar * (z_bar - rs)  # (27)
    return PaperGeometry(m_s, m_b, M, x_bar, z_bar, path_radius(obj), I_X, I_Y, I_Z, I_XZ)


class TiltedGeometry(NamedTuple):
    """Exact rigid geometry of the object resting on the surface (distances from the apex A).

    ``s_*`` are distances along the (tilted) axle line from A; ``u_*`` their projections on the surface;
    ``rho_*`` the distances of the contact points from A (on the surface, along the axle's projection).
    """

    alpha: object  # axle tilt against the surface, rad: tan(alpha) = (r_b - r_s) cos(alpha) / L0
    m_s: object
    m_b: object
    m_ax: object
    M: object  # total mass incl. axle, kg
    s_s: object  # small wheel centre, m
    s_b: object  # big wheel centre, m
    s_ax: object  # axle centre, m
    s_G: object  # CoG, m
    u_s: object  # small wheel centre projected, m  (= R + (b/2) cos(alpha))
    u_b: object
    d_G: object  # CoG projected, m
    z_G: object  # CoG height above the surface, m
    rho_s: object  # small contact point, m (= r_s / sin(alpha))
    rho_b: object  # big contact point, m (= r_b / sin(alpha))
    h_s: object  # small wheel centre height, m
    h_b: object  # big wheel centre height, m
    I_a: object  # moment of inertia about the axle's axis, kg m^2
    I_t: object  # transverse moment of inertia about A, kg m^2
    I_tG: object  # transverse moment of inertia about the CoG, kg m^2

    def inertia_about_cog(self):
        """3x3 inertia tensor about the CoG in the path-based frame (X along the axle's projection towards the
        big wheel, Y along the direction of travel, Z normal to the surface); off-diagonal sign convention as
        in the paper's (50) (the tensor's own entries)."""
        ca, sa = jnp.cos(self.alpha), jnp.sin(self.alpha)
        a = jnp.stack([ca, jnp.zeros_like(ca), sa])
        return self.I_a * jnp.outer(a, a) + self.I_tG * (jnp.eye(3) - jnp.outer(a, a))


def tilt_angle(obj: ObjectParams):
    """alpha with tan(alpha) = dr cos(alpha) / L0, dr = r_b - r_s: wheel centre heights differ by dr cos(alpha)
    while their horizontal (on-surface) separation is L0. Closed form: tan^2 = (sqrt(1 + 4 q^2) - 1) / 2,
    q = dr / L0 (written as 2 q^2 / (1 + sqrt(1 + 4 q^2)) to avoid cancellation)."""
    q = (obj.r_big - obj.r_small) / obj.axle_length
    t2 = 2 * q**2 / (1 + jnp.sqrt(1 + 4 * q**2))
    return jnp.arctan(jnp.sqrt(t2))


def tilted_geometry(obj: ObjectParams) -> TiltedGeometry:
    """Exact geometry and inertia (about A and the CoG) of the object with a tilted axle."""
    alpha = tilt_angle(obj)
    ca, sa = jnp.cos(alpha), jnp.sin(alpha)
    rs, rb, b = obj.r_small, obj.r_big, obj.wheel_width
    m_s, m_b = wheel_masses(obj)
    m_ax = obj.axle_mass
    L = obj.axle_length / ca  # centre-to-centre distance along the axle
    # Lowest rim point of the small wheel is on its outer face: (s_s - b/2) sin(alpha) = r_s cos(alpha).
    s_s = rs * ca / sa + 0.5 * b
    s_b = s_s + L
    s_ax = s_s + 0.5 * L
    l_ax = L - b  # the axle joins the inner face centres
    M = m_s + m_b + m_ax
    s_G = (m_s * s_s + m_b * s_b + m_ax * s_ax) / M
    I_a = 0.5 * (m_s * rs**2 + m_b * rb**2 + m_ax * obj.axle_radius**2)
    I_t = (
        m_s * (3 * rs**2 + b**2) / 12
        + m_s * s_s**2
        + m_b * (3 * rb**2 + b**2) / 12
        + m_b * s_b**2
        + m_ax * (3 * obj.axle_radius**2 + l_ax**2) / 12
        + m_ax * s_ax**2
    )
    I_tG = I_t - M * s_G**2
    return TiltedGeometry(
        alpha=alpha,
        m_s=m_s,
        m_b=m_b,
        m_ax=m_ax,
        M=M,
        s_s=s_s,
        s_b=s_b,
        s_ax=s_ax,
        s_G=s_G,
        u_s=s_s * ca,
        u_b=s_b * ca,
        d_G=s_G * ca,
        z_G=s_G * sa,
        rho_s=rs / sa,
        rho_b=rb / sa,
        h_s=s_s * sa,
        h_b=s_b * sa,
        I_a=I_a,
        I_t=I_t,
        I_tG=I_tG,
    )

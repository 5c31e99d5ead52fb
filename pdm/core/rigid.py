"""Rigid-body maths shared by the models (one copy each): quaternions, square roots and norms with finite
derivatives at 0, the contact point of a sharp-edged wheel on a plane, and the classical RK4 step.

Pure JAX, no model knowledge: the rolling model, the penalty model and the twin's analysis all read their
geometry through these functions, so that a fix reaches every model at once.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

__all__ = ["quat_mul", "quat_to_mat", "rim_contact", "rk4_step", "safe_norm", "safe_sqrt", "unit_quat"]


def safe_sqrt(x):
    """sqrt(x) for x > 0, 0 elsewhere, with a finite (zero) derivative at and below 0 -- so that a branch that
    ``jnp.where`` does not select never injects an infinite or NaN gradient."""
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


def safe_norm(v, axis=-1):
    """|v| along ``axis`` with a zero (not NaN) derivative at v = 0."""
    return safe_sqrt(jnp.sum(v * v, axis=axis))


def quat_mul(a, b):
    """Hamilton product a b of quaternions (w, x, y, z), shapes (4,)."""
    w1, x1, y1, z1 = a[0], a[1], a[2], a[3]
    w2, x2, y2, z2 = b[0], b[1], b[2], b[3]
    return jnp.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def quat_to_mat(q):
    """Rotation matrix (..., 3, 3) of unit quaternions ``q`` (..., 4) = (w, x, y, z), body -> world.

    The unit-quaternion formula (1 - 2 (y^2 + z^2), ...): a caller whose quaternion may have drifted off the unit
    sphere normalises first (:func:`unit_quat`; the twin does, for recorded qpos). The penalty model keeps its
    RK4 stages on this formula and renormalises after every step: dividing by |q|^2 inside the derivative made
    its forward-mode tangents diverge over a 2.8 s run (tests/test_penalty.py, 1e25 against 0.46)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack(
        [
            jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def unit_quat(q):
    """``q`` (..., 4) divided by its norm."""
    return q / jnp.sqrt(jnp.sum(q * q, axis=-1, keepdims=True))


def rim_contact(axis, half_width):
    """Where a sharp-edged wheel touches the plane z = 0: (``down``, ``side``) such that the contact point of a
    wheel of radius r centred at c is ``c + side * axis - r * down``.

    ``axis`` (..., 3): the unit axle direction (small -> big wheel). ``down`` (..., 3): the unit vector in the
    rim's plane towards the surface normal's projection (its opposite points at the lowest rim point);
    ``side`` (..., 1): the offset [m] to the lower face -- the face towards the small wheel while the axle rises
    (axis_z >= 0), the other one otherwise -- i.e. the exact lowest point of the cylinder."""
    zhat = jnp.array([0.0, 0.0, 1.0])
    up = zhat - axis[..., 2:3] * axis  # |up|^2 = 1 - axis_z^2 > 0 for an axle that is not vertical
    up = up / jnp.maximum(safe_norm(up)[..., None], 1e-12)
    side = jnp.where(axis[..., 2:3] >= 0, -1.0, 1.0) * half_width
    return up, side


def rk4_step(f: Callable, y, dt):
    """One classical fourth-order Runge-Kutta step of y' = f(y) over ``dt``; ``y`` any pytree of arrays (the
    derivative ``f(y)`` has the same structure)."""

    def add(a, k, h):
        return jax.tree_util.tree_map(lambda ai, ki: ai + h * ki, a, k)

    k1 = f(y)
    k2 = f(add(y, k1, 0.5 * dt))
    k3 = f(add(y, k2, 0.5 * dt))
    k4 = f(add(y, k3, dt))
    return jax.tree_util.tree_map(lambda yi, a, b, c, d: yi + dt / 6.0 * (a + 2 * b + 2 * c + d), y, k1, k2, k3, k4)

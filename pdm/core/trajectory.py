"""The sampled motion of one run, the same type for every model, and the surface -> level-world frame map."""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

__all__ = ["Trajectory", "to_world"]


class Trajectory(NamedTuple):
    """Time-sampled motion of one parameter set; shapes (n_frames,) or (n_frames, 3).

    Positions in m in the surface frame of ``--trajectory``: origin at the small wheel centre's start
    (projected), x along the initial axle towards the big wheel, y down the slope, z along the normal.
    ``cog_world`` is the CoG in a level world frame (X = x, Y horizontal down-slope, Z up): the helix.
    """

    t: object
    theta: object
    theta_dot: object
    small_center: object
    big_center: object
    small_contact: object
    big_contact: object
    cog: object
    cog_world: object
    N_small: object
    N_big: object
    mu_small: object
    mu_big: object
    energy: object


def to_world(xyz, beta):
    """Surface frame -> level world frame (X across the slope, Y horizontal down-slope, Z up)."""
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    return jnp.stack([x, y * jnp.cos(beta) + z * jnp.sin(beta), -y * jnp.sin(beta) + z * jnp.cos(beta)], -1)

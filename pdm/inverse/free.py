"""Free parameters of a fit or a design: bounds (stated, or the parameter's validity rules), scales, and the smooth transform to
an unconstrained vector z in which the optimiser works (a sigmoid between two bounds, a scaled softplus above a
lower or below an upper bound, an affine map when unbounded): x = T(z) never crosses a bound."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..core.errors import ConfigError
from ..core.params import bounds_of, field_info
from ..core.units import format_quantity

__all__ = ["BIG_RESIDUAL", "FreeParam", "Transform", "TransformArrays", "default_bounds", "dx_dz", "make_free", "to_x"]

BIG_RESIDUAL = 1e6  # residual (in sigmas) given to a non-finite model output, so that line searches back off


# ------------------------------------------------------------------------------------------- free parameters
@dataclasses.dataclass(frozen=True)
class FreeParam:
    """One free parameter: ``name`` a dotted path or ``time_offset[<label>]``; values SI; ``lower``/``upper`` may be
    None (unbounded on that side); ``scale`` the typical size of a change (sets the unconstrained units)."""

    name: str
    initial: float
    lower: float | None = None
    upper: float | None = None
    dim: str = "dimensionless"
    scale: float = 1.0

    def __post_init__(self):
        lo, hi, x0 = self.lower, self.upper, self.initial
        if lo is not None and hi is not None and not lo < hi:
            raise ConfigError(f"free.{self.name}.bounds", [lo, hi], "lower bound must be below the upper bound")
        if (lo is not None and not x0 > lo) or (hi is not None and not x0 < hi):
            raise ConfigError(f"free.{self.name}.initial", x0, f"must lie strictly inside the bounds [{lo}, {hi}]")


def default_bounds(path: str) -> tuple[float | None, float | None]:
    """Physical bounds [SI] of a parameter when the user gives none: those of its validity rules
    (:func:`pdm.core.params.bounds_of`, e.g. slope (0, 45] deg, radii 1 mm-1 m, friction 0-2), so that a fit never
    steps where the rules refuse; a time offset: +-0.2 s."""
    if path.startswith("time_offset"):
        return -0.2, 0.2
    return bounds_of(path)


def _typical_scale(fp_initial: float, lower, upper, dim: str) -> float:
    floors = {"length": 1e-3, "angle": 1e-3, "time": 1e-2, "mass": 1e-3, "density": 1.0, "dimensionless": 1e-3}
    ref = abs(fp_initial - lower) if lower is not None else abs(fp_initial)
    if upper is not None:
        ref = min(ref, abs(upper - fp_initial)) if ref > 0 else abs(upper - fp_initial)
    return max(ref, floors.get(dim, 1e-3))


def make_free(name: str, initial: float, lower=None, upper=None, dim: str | None = None) -> FreeParam:
    """A :class:`FreeParam` with default bounds and scale filled in."""
    if dim is None:
        dim = "time" if name.startswith("time_offset") else field_info(name).get("dim", "dimensionless")
    dlo, dhi = default_bounds(name)
    # Stated bounds may narrow the parameter's valid range, never widen it: a fit stepping to 50 deg of slope
    # would evaluate parameter sets the validity rules refuse (and report them as a result).
    for b, limit, outside in ((lower, dlo, lambda b, lim: b < lim), (upper, dhi, lambda b, lim: b > lim)):
        if b is not None and limit is not None and outside(b, limit):
            lo_t = "-inf" if dlo is None else format_quantity(dlo, dim)
            hi_t = "inf" if dhi is None else format_quantity(dhi, dim)
            raise ConfigError(
                f"free.{name}.bounds", [lower, upper], f"must lie within {name}'s valid range [{lo_t}, {hi_t}]"
            )
    lo = dlo if lower is None else lower
    hi = dhi if upper is None else upper
    return FreeParam(name, float(initial), lo, hi, dim, _typical_scale(float(initial), lo, hi, dim))


class TransformArrays(NamedTuple):
    """The data of :func:`to_x` for n free parameters, each (n,): ``kind`` 0 unbounded, 1 lower bound only, 2 upper
    only, 3 both; ``lo``/``hi`` the bounds [SI] (0 where absent); ``scale`` the typical change [SI]; ``x0`` the
    initial values [SI]. A pytree of arrays: an argument of the compiled objectives, not a constant."""

    kind: Any
    lo: Any
    hi: Any
    scale: Any
    x0: Any


class Transform:
    """x = T(z) elementwise for a list of :class:`FreeParam`; jittable, differentiable, bounds never crossed."""

    def __init__(self, free: Sequence[FreeParam]):
        self.free = tuple(free)
        self.kind = np.array([(f.lower is not None) + 2 * (f.upper is not None) for f in free], dtype=int)
        self.lo = np.array([f.lower if f.lower is not None else 0.0 for f in free], dtype=float)
        self.hi = np.array([f.upper if f.upper is not None else 0.0 for f in free], dtype=float)
        self.s = np.array([f.scale for f in free], dtype=float)
        self.x0 = np.array([f.initial for f in free], dtype=float)

    def arrays(self) -> TransformArrays:
        """The transform's data for :func:`to_x` as JAX arrays."""
        return TransformArrays(*(jnp.asarray(a) for a in (self.kind, self.lo, self.hi, self.s, self.x0)))

    def to_x(self, z):
        """Unconstrained z (n,) -> physical x (n,) [SI]."""
        return to_x(z, self.arrays())

    def to_z(self, x):
        """Physical x (n,) strictly inside the bounds -> z (n,) (NumPy)."""
        x = np.asarray(x, dtype=float)
        z = np.empty_like(x)
        for i, k in enumerate(self.kind):
            if k == 3:
                u = (x[i] - self.lo[i]) / (self.hi[i] - self.lo[i])
                z[i] = math.log(u / (1 - u))
            elif k == 1:
                v = (x[i] - self.lo[i]) / self.s[i]
                z[i] = v + math.log(-math.expm1(-v))  # inverse softplus
            elif k == 2:
                v = (self.hi[i] - x[i]) / self.s[i]
                z[i] = -(v + math.log(-math.expm1(-v)))
            else:
                z[i] = (x[i] - self.x0[i]) / self.s[i]
        return z


def to_x(z, tr: TransformArrays):
    """Unconstrained z (n,) -> physical x (n,) [SI] for the transform data ``tr``; jittable."""
    kind, lo, hi, s, x0 = tr
    both = lo + (hi - lo) * jax.nn.sigmoid(z)
    lower = lo + s * jax.nn.softplus(z)
    upper = hi - s * jax.nn.softplus(-z)
    free = x0 + s * z
    return jnp.where(kind == 3, both, jnp.where(kind == 1, lower, jnp.where(kind == 2, upper, free)))


def dx_dz(z, tr):
    """Elementwise derivative of the bounds transform (n,)."""
    return jax.jvp(lambda u: to_x(u, tr), (z,), (jnp.ones_like(z),))[1]

"""optax L-BFGS with a zoom line search, run as one jitted ``lax.while_loop`` (optax's documented pattern).

The objectives here (fits, designs) come with their own gradient, computed in forward mode: the problems have few
parameters and long time integrations, and the MJX twin only supports forward mode through its constraint solver.
The line search differentiates its ``value_fn`` with ``jax.value_and_grad``; a ``jax.custom_vjp`` hands it that
gradient, so nothing is ever differentiated in reverse mode and nothing leaves the compiled program (no host
callbacks). One compiled program per (objective, settings, argument shapes), reused by every call.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping
from typing import Literal, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..core.errors import ConfigError
from ..core.names import did_you_mean

__all__ = ["MinimizeResult", "Optimizer", "minimize", "minimize_host"]

#: Why :func:`minimize` stopped, in the order of the compiled program's integer codes (0 = still running).
REASONS = ("running", "gtol", "ftol", "max_iter", "linesearch", "nonfinite")


class MinimizeResult(NamedTuple):
    """What :func:`minimize` / :func:`minimize_host` return (NumPy values, in the optimiser's unconstrained units).

    ``z`` (n,) the solution; ``cost`` f(z); ``grad_inf`` max |df/dz|; ``iterations`` L-BFGS iterations done;
    ``reason`` why it stopped (:data:`REASONS` less 'running'); ``history`` (iterations + 1, 2) of (f, |g|_inf)
    per L-BFGS iteration; ``adam_history`` (adam_steps,) of f; ``nonfinite_jacobian`` the names of parameters
    whose residual derivatives were not finite at z (set by the fit, which checks them; empty otherwise)."""

    z: np.ndarray
    cost: float
    grad_inf: float
    iterations: int
    reason: Literal["gtol", "ftol", "max_iter", "linesearch", "nonfinite"]
    history: np.ndarray
    adam_history: np.ndarray
    nonfinite_jacobian: tuple[str, ...] = ()

    def __getitem__(self, key):
        """By field name too (``res["reason"]``: the keys of the dict this result used to be), or by position."""
        return getattr(self, key) if isinstance(key, str) else tuple.__getitem__(self, key)


@dataclasses.dataclass(frozen=True)
class Optimizer:
    """Settings of :func:`minimize`: ``adam_steps`` Adam steps at ``adam_learning_rate`` (in unconstrained units)
    first, then up to ``max_iter`` L-BFGS iterations (``memory_size`` pairs, zoom line search of at most
    ``max_linesearch_steps``) until the gradient's largest component is <= ``gtol`` * (1 + cost) or the relative
    cost change is <= ``ftol`` for 3 iterations in a row; ``gn_rtol`` is the Gauss-Newton optimality check
    (fits only)."""

    adam_steps: int = 0
    adam_learning_rate: float = 0.02
    max_iter: int = 200
    memory_size: int = 10
    max_linesearch_steps: int = 30
    gtol: float = 1e-9
    ftol: float = 1e-14
    gn_rtol: float = 1e-6

    @classmethod
    def from_mapping(cls, d: Mapping | None, field: str = "optimizer") -> Optimizer:
        d = dict(d or {})
        names = {f.name: f for f in dataclasses.fields(cls)}
        kw = {}
        for k, v in d.items():
            if k not in names:
                raise ConfigError(f"{field}.{k}", v, f"is not an optimizer setting{did_you_mean(k, names)}")
            typ = int if names[k].type in ("int", int) else float
            try:
                kw[k] = typ(v)
            except (TypeError, ValueError, OverflowError):
                raise ConfigError(f"{field}.{k}", v, f"must be a number ({typ.__name__})") from None
            if (
                not np.isfinite(kw[k])
                or kw[k] < 0
                or (k in ("max_iter", "memory_size", "max_linesearch_steps") and kw[k] < 1)
            ):
                raise ConfigError(f"{field}.{k}", v, "must be positive")
            if k in ("max_iter", "adam_steps") and kw[k] > 100_000:
                raise ConfigError(f"{field}.{k}", v, "must be at most 100,000")
        return cls(**kw)


def minimize(fun: Callable, z0, opt: Optimizer, args=()) -> MinimizeResult:
    """Minimise f(z) given ``fun(z, *args) -> (f, df/dz)``, a pure JAX function (jittable; ``args`` a pytree of
    arrays): an optional Adam warm-up, then L-BFGS with a zoom line search, all in one jitted program.

    Stops when the gradient's largest component is <= gtol * (1 + |f|), when the relative change of f stays
    <= ftol for 3 iterations, when the line search finds no decrease, or after ``max_iter`` iterations.
    Returns a :class:`MinimizeResult`.

    >>> import jax, jax.numpy as jnp
    >>> jax.config.update("jax_enable_x64", True)
    >>> def fun(z, c):  # f = |z - c|^2 with its gradient
    ...     return jnp.sum((z - c) ** 2), 2 * (z - c)
    >>> res = minimize(fun, jnp.zeros(2), Optimizer(), (jnp.array([1.0, -2.0]),))
    >>> [round(float(v), 6) for v in res.z], res.reason
    ([1.0, -2.0], 'gtol')
    """
    out = _program(fun, opt)(jnp.asarray(z0, dtype=float), tuple(args))
    out = jax.tree_util.tree_map(np.asarray, out)
    k = int(out["iterations"])
    return MinimizeResult(
        z=out["z"],
        cost=float(out["cost"]),
        grad_inf=float(out["grad_inf"]),
        iterations=k,
        reason=REASONS[int(out["reason"])],
        history=out["history"][: k + 1],
        adam_history=out["adam_history"],
    )


def _zero_cotangent(x):
    x = jnp.asarray(x)
    if jnp.issubdtype(x.dtype, jnp.inexact):
        return jnp.zeros_like(x)
    return np.zeros(x.shape, dtype=jax.dtypes.float0)


def _objective(fun: Callable):
    """f(z, args) with the custom VJP ct * df/dz (df/dz from ``fun``, forward mode), zero for ``args``."""

    @jax.custom_vjp
    def f(z, args):
        return fun(z, *args)[0]

    def fwd(z, args):
        val, g = fun(z, *args)
        return val, (g, args)

    def bwd(res, ct):
        g, args = res
        return ct * g, jax.tree_util.tree_map(_zero_cotangent, args)

    f.defvjp(fwd, bwd)
    return f


def _adam_warmup(fun: Callable, opt: Optimizer, z0, args):
    """``opt.adam_steps`` Adam steps from z0 (traced): (the best z seen, f per step (adam_steps,))."""
    import optax

    if opt.adam_steps <= 0:
        return z0, jnp.zeros((0,))
    adam = optax.adam(opt.adam_learning_rate)

    def adam_step(carry, _):
        z, st, best_z, best_f = carry
        val, g = fun(z, *args)
        better = val < best_f
        best_z = jnp.where(better, z, best_z)
        best_f = jnp.where(better, val, best_f)
        upd, st = adam.update(g, st, z)
        return (optax.apply_updates(z, upd), st, best_z, best_f), val

    init = (z0, adam.init(z0), z0, jnp.inf)
    (_, _, z0, _), adam_hist = jax.lax.scan(adam_step, init, None, length=opt.adam_steps)
    return z0, adam_hist


def _stop_code(k, small, ls_failed, finite, ginf, fn, opt: Optimizer):
    """The integer code of :data:`REASONS` after an L-BFGS iteration (0: go on)."""
    return jnp.where(
        ~finite,
        5,
        jnp.where(
            ginf <= opt.gtol * (1 + jnp.abs(fn)),
            1,
            jnp.where(small >= 3, 2, jnp.where(ls_failed, 4, jnp.where(k >= opt.max_iter, 3, 0))),
        ),
    )


def _lbfgs(fun: Callable, value: Callable, opt: Optimizer, z0, args) -> dict:
    """L-BFGS with optax's zoom line search from z0 as one ``lax.while_loop`` (traced); the final carry."""
    import optax

    def value_fn(z, args):
        return value(z, args)

    solver = optax.lbfgs(
        memory_size=opt.memory_size,
        linesearch=optax.scale_by_zoom_linesearch(
            max_linesearch_steps=opt.max_linesearch_steps, initial_guess_strategy="one"
        ),
    )
    f0, g0 = fun(z0, *args)
    g0inf = jnp.max(jnp.abs(g0))
    hist = jnp.full((opt.max_iter + 1, 2), jnp.nan).at[0].set(jnp.stack([f0, g0inf]))

    def body(c):
        # The line search leaves value and gradient at the new point in the state: carry them (what
        # optax.value_and_grad_from_state does).
        z, st, val, g = c["z"], c["state"], c["cost"], c["grad"]
        upd, st = solver.update(g, st, z, value=val, grad=g, value_fn=value_fn, args=args)
        zn = optax.apply_updates(z, upd)
        fn = optax.tree_utils.tree_get(st, "value")
        gn = optax.tree_utils.tree_get(st, "grad")
        info = optax.tree_utils.tree_get(st, "info")
        k = c["k"] + 1
        ginf = jnp.max(jnp.abs(gn))
        rel = jnp.abs(val - fn) / jnp.maximum(jnp.abs(fn), 1e-300)
        small = jnp.where(rel <= opt.ftol, c["small"] + 1, 0)
        ls_failed = (info.decrease_error > 0) & (fn >= val)
        finite = jnp.isfinite(fn) & jnp.all(jnp.isfinite(zn))
        keep = finite & ~ls_failed
        return {
            "z": jnp.where(keep, zn, z),
            "state": st,
            "k": k,
            "small": small,
            "cost": jnp.where(keep, fn, val),
            "grad": jnp.where(keep, gn, g),
            "grad_inf": jnp.where(keep, ginf, jnp.max(jnp.abs(g))),
            "reason": _stop_code(k, small, ls_failed, finite, ginf, fn, opt),
            "history": c["history"].at[k].set(jnp.stack([fn, ginf])),
        }

    r0 = jnp.where(g0inf <= opt.gtol * (1 + jnp.abs(f0)), 1, jnp.where(jnp.isfinite(f0), 0, 5))
    c0 = {
        "z": z0,
        "state": solver.init(z0),
        "k": jnp.asarray(0),
        "small": jnp.asarray(0),
        "cost": f0,
        "grad": g0,
        "grad_inf": g0inf,
        "reason": r0,
        "history": hist,
    }
    return jax.lax.while_loop(lambda c: c["reason"] == 0, body, c0)


@functools.lru_cache(maxsize=32)
def _program(fun: Callable, opt: Optimizer):
    """The jitted ``run(z0, args)``: the Adam warm-up, then L-BFGS; a dict of the result's arrays."""
    value = _objective(fun)

    def run(z0, args):
        z0, adam_hist = _adam_warmup(fun, opt, z0, args)
        c = _lbfgs(fun, value, opt, z0, args)
        return {
            "z": c["z"],
            "cost": c["cost"],
            "grad_inf": c["grad_inf"],
            "iterations": c["k"],
            "reason": c["reason"],
            "history": c["history"],
            "adam_history": adam_hist,
        }

    return jax.jit(run)


def minimize_host(value_and_grad: Callable, z0, opt: Optimizer) -> MinimizeResult:
    """:func:`minimize` for an objective that is not traceable (native MuJoCo with finite differences):
    ``value_and_grad(z) -> (f, df/dz)`` on NumPy vectors, run from a plain Python loop. The L-BFGS direction is
    optax's (``optax.scale_by_lbfgs``); the step is an Armijo backtracking line search on the host (a zoom line
    search needs a traceable objective). Same stopping rules and result as :func:`minimize` (no Adam)."""
    import optax

    z = np.asarray(z0, dtype=float)
    f, g = (np.asarray(a, dtype=float) for a in value_and_grad(z))
    f = float(f)
    lbfgs = optax.scale_by_lbfgs(memory_size=opt.memory_size)
    state = lbfgs.init(jnp.asarray(z))
    history = [(f, float(np.max(np.abs(g))))]
    reason, small, k = "running", 0, 0
    if history[0][1] <= opt.gtol * (1 + abs(f)):
        reason = "gtol"
    while reason == "running":
        upd, state = lbfgs.update(jnp.asarray(g), state, jnp.asarray(z))
        d = -np.asarray(upd)
        slope = float(g @ d)
        if not slope < 0:  # not a descent direction (a stale curvature pair): steepest descent instead
            d, slope = -g, -float(g @ g)
        step, accepted = 1.0, False
        for _ in range(opt.max_linesearch_steps):
            zn = z + step * d
            fn, gn = (np.asarray(a, dtype=float) for a in value_and_grad(zn))
            fn = float(fn)
            if np.isfinite(fn) and fn <= f + 1e-4 * step * slope:
                accepted = True
                break
            step *= 0.5
        k += 1
        if not accepted:
            reason = "linesearch"
            history.append((f, float(np.max(np.abs(g)))))
            break
        rel = abs(f - fn) / max(abs(fn), 1e-300)
        small = small + 1 if rel <= opt.ftol else 0
        z, f, g = zn, fn, gn
        ginf = float(np.max(np.abs(g)))
        history.append((f, ginf))
        if not (np.isfinite(f) and np.all(np.isfinite(z))):
            reason = "nonfinite"
        elif ginf <= opt.gtol * (1 + abs(f)):
            reason = "gtol"
        elif small >= 3:
            reason = "ftol"
        elif k >= opt.max_iter:
            reason = "max_iter"
    return MinimizeResult(
        z=z,
        cost=f,
        grad_inf=float(np.max(np.abs(g))),
        iterations=k,
        reason=reason,
        history=np.asarray(history, dtype=float),
        adam_history=np.zeros(0),
    )

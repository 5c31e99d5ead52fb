"""Twin fits on native MuJoCo with central finite differences (``pdm-sim fit --model twin``, ``derivatives:
central``; docs/fit_design.md).

MJX's forward-mode derivatives through a 4 s run cost minutes of compilation and run time on a CPU; native MuJoCo
runs the same model (the twin's two backends integrate identically, docs/twin.md) at ~200k steps/s per core.
This module gives :func:`pdm.inverse.fit.fit` an objective of the same signature as the compiled one --
``full(z, tr, data) -> (f, g, r, J, x, predictions)`` -- computed on the host: per evaluation one batch of
1 + 2k native simulations (the free values and each of the k physical free parameters stepped by +-h, h = 1e-4
of its typical scale; MuJoCo's threads run the batch on all cores), and the residuals' derivative with respect to
each time offset by central differences of the sampling time on the same simulation (h = 0.1 ms; the offset only
moves the sampling times). It is not traceable, so optax's L-BFGS drives it from a plain Python loop
(:func:`pdm.inverse.optimize.minimize_host`). Tracked runs only (summary tables of the
twin keep MJX's forward mode).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..core import registry as _registry
from ..core.params import batch, replace
from ..models.batch import trajectory_state, twin_simulate_batch
from .free import BIG_RESIDUAL, dx_dz, to_x

__all__ = ["native_full", "supported"]

FD_REL_STEP = 1e-4  # of the parameter's typical scale (FreeParam.scale)
FD_TIME_STEP = 1e-4  # s, for the time offsets


def supported(problem) -> bool:
    """Whether a problem can use the native finite-difference objective: the twin model, tracked runs only."""
    return _registry.get(problem.model).has(_registry.Capability.CENTRAL) and all(
        d.kind == "trajectory" for d in problem.datasets
    )


@jax.jit
def _states(traj, times):
    """Heading (R, k) and small-centre xy (R, k, 2) of a batch of trajectories (R rows) at times (k,) or (R, k)."""

    def one(tr, t):
        h, xyz = trajectory_state(tr, t)
        return h, xyz[:, :2]

    return jax.vmap(one)(traj, times)


def native_full(problem):
    """The host objective ``full(z, tr, data)`` of :func:`pdm.inverse.fit._compiled`'s first function for ``problem``
    (``tr`` the transform's arrays; ``data`` ignored), by native MuJoCo and central differences."""
    names = problem.names
    free = problem.free
    phys = [i for i, n in enumerate(names) if not n.startswith("time_offset")]
    h = np.array([FD_REL_STEP * free[i].scale for i in phys])

    def run_dataset(d, x):
        """Residual blocks and their Jacobian (rows, n) for one tracked run at x."""
        run = d.data
        p0 = replace(problem.params_at(x, d.overrides), {"twin.backend": "mujoco"})
        # rows: x, then x + h_j e_j and x - h_j e_j for each physical free parameter (h is 1e-4 of the distance
        # to the nearest bound at the start, so the steps stay inside the physical range)
        rows = [x.copy()]
        for j, i in enumerate(phys):
            for s in (1.0, -1.0):
                xx = x.copy()
                xx[i] += s * h[j]
                rows.append(xx)
        vals = {names[i]: np.array([r[i] for r in rows]) for i in phys}
        if vals:
            params, axes = batch(p0, vals)
        else:
            params, axes = batch(p0, {"platform.slope": np.array([float(p0.platform.slope)])})
        traj = twin_simulate_batch(params, axes)[0]
        tau = x[names.index(d.offset)] if d.offset is not None else d.offset_value
        t = run.t - tau
        R = len(rows)
        times = np.broadcast_to(t, (R, t.size))
        heading, xy = (np.asarray(a) for a in _states(traj, jnp.asarray(times)))
        sw = np.sqrt(run.weight)
        use_h = bool(d.use_heading and run.heading is not None)

        def resid(hd, pxy):
            parts = [((pxy - run.xy) / d.sigma_xy * sw[:, None]).ravel()]
            if use_h:
                parts.append((hd - run.heading) / d.sigma_heading * sw)
            return np.concatenate(parts)

        r = resid(heading[0], xy[0])
        J = np.zeros((r.size, len(names)))
        for j, i in enumerate(phys):
            rp = resid(heading[1 + 2 * j], xy[1 + 2 * j])
            rm = resid(heading[2 + 2 * j], xy[2 + 2 * j])
            J[:, i] = (rp - rm) / (2 * h[j])
        if d.offset is not None:
            k = names.index(d.offset)
            tt = np.stack([t - FD_TIME_STEP, t + FD_TIME_STEP])  # model time = t - tau: tau + h -> t - h
            one = jax.tree_util.tree_map(lambda a: np.repeat(a[:1], 2, axis=0), traj)
            hh, xx = (np.asarray(a) for a in _states(one, jnp.asarray(tt)))
            J[:, k] = (resid(hh[0], xx[0]) - resid(hh[1], xx[1])) / (2 * FD_TIME_STEP)
        return r, J, (heading[0], xy[0])

    def full(z, tr, data=None):
        z = jnp.asarray(z)
        x = np.asarray(problem.transform().to_x(z) if tr is None else to_x(z, tr))
        rs, Js, preds = [], [], []
        for d in problem.datasets:
            r, J, pred = run_dataset(d, x)
            rs.append(r)
            Js.append(J)
            preds.append(pred)
        r = np.concatenate(rs)
        J = np.concatenate(Js)
        bad = ~np.isfinite(r)
        r = np.where(bad, BIG_RESIDUAL, r)
        J = np.where(np.isfinite(J), J, np.nan if bad.any() else 0.0)
        m = r.size
        f = 0.5 * float(r @ r) / m
        g = (J.T @ r / m) * np.asarray(dx_dz(z, tr))
        return f, g, r, J, x, preds

    return full

"""Uncertainty of a least-squares fit when the model is not the world (``pdm-sim fit``; docs/fit_design.md).

The Gauss-Newton covariance s^2 (J^T J)^-1 assumes independent residuals and a correct model. A rigid rolling model
fitted to a compliant, creeping object (or to the MuJoCo twin) leaves smooth, time-correlated residuals; the
parameters absorb the model error and that covariance reports the noise alone. This module has the pieces that
make the intervals honest, as pure NumPy/SciPy functions of the fit's residuals r (m,), Jacobian J (m, n) (w.r.t.
the SI parameters) and the layout of the residuals in time:

* :func:`residual_layout` -- which trajectory, frame and component each residual belongs to;
* :func:`ar1_covariance` (the default) -- a sandwich covariance with each residual series modelled as a smooth
  AR(1) misfit plus white noise, its misfit variance corrected for the part the fit absorbed;
* :func:`hac_covariance` -- the Newey-West (Bartlett-kernel HAC) sandwich covariance, per trajectory, with the
  bandwidth rule of :func:`bandwidth` (Andrews' AR(1) plug-in, or Newey-West's fixed rule);
* :func:`block_bootstrap_covariance` -- a moving-block bootstrap over time of the residuals, linearised (one
  Gauss-Newton step per resample, so it costs no refits);
* :func:`diagnostics` -- lag-1 autocorrelation and Durbin-Watson per trajectory and component, with a plain warning
  rule (:func:`structure_warning`);
* :func:`model_form_refit` -- the systematic (model-form) term: refit the fitted model to data made by the other
  fidelity level (the MuJoCo twin) at the fitted values, in every contact setting of :data:`CONTACT_BRACKET`;
  :func:`discrepancy_term` weights the members' shifts by how much of each one's residual pattern the data show
  (a linear discrepancy posterior: what the data exclude drops out, what they cannot see keeps its prior, what
  they show is carried); issue 12's term (the largest shift over a solref bracket scaled by :func:`misfit_scale`)
  stays a candidate;
* :func:`bounded_interval` -- intervals computed in a transform space (log above a lower bound, logit between two
  bounds) and mapped back, so that they never cross a bound.

No statsmodels dependency: the HAC estimator is 20 lines and is checked against a hand computation (and against
statsmodels' ``cov_hac`` when that package is installed) in ``tests/test_fit_stats.py``; statsmodels has no
estimator of the AR(1)-misfit-plus-noise sandwich, whose O(T n^2) Toeplitz sum is checked there against the dense
product.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ..core.data import TrackedRun
from ..core.jsonsafe import json_number
from ..core.params import replace
from ..models.batch import state_at

__all__ = [
    "CONTACT_BRACKET",
    "Discrepancy",
    "Layout",
    "ar1_covariance",
    "bandwidth",
    "block_bootstrap_covariance",
    "bounded_interval",
    "bracket_members",
    "diagnostics",
    "discrepancy_from_gram",
    "discrepancy_term",
    "durbin_watson",
    "hac_covariance",
    "intervals",
    "lag1_autocorrelation",
    "misfit_scale",
    "model_form_refit",
    "model_form_shift",
    "residual_layout",
    "structure_warning",
    "structured",
    "to_json",
    "uncertainty",
]

# Warning rule of :func:`structure_warning`: residuals are called "structured" when a trajectory component's lag-1
# autocorrelation exceeds both this value and WARN_SIGMAS / sqrt(T) (T frames; independent residuals give a lag-1
# autocorrelation of about N(0, 1/T), so 3 / sqrt(T) is a 3-sigma excess).
WARN_RHO = 0.2
WARN_SIGMAS = 3.0


class Layout:
    """Where each of a fit's m residuals sits: ``block`` (m,) the trajectory (or -1 for an independent datum such
    as a summary-table row), ``frame`` (m,) its frame index within the block, ``component`` (m,) 0 = x, 1 = y,
    2 = heading (-1 for summaries); ``labels`` one per block; ``n_frames`` per block."""

    def __init__(self, block, frame, component, labels, n_frames):
        self.block = np.asarray(block, dtype=int)
        self.frame = np.asarray(frame, dtype=int)
        self.component = np.asarray(component, dtype=int)
        self.labels = list(labels)
        self.n_frames = list(n_frames)

    @property
    def m(self) -> int:
        return int(self.block.size)

    def series(self):
        """(trajectory index, component, residual indices in frame order) for every trajectory component."""
        for b in range(len(self.labels)):
            for c in (0, 1, 2):
                sel = np.flatnonzero((self.block == b) & (self.component == c))
                if sel.size:
                    yield b, c, sel[np.argsort(self.frame[sel], kind="stable")]


def residual_layout(datasets) -> Layout:
    """The :class:`Layout` of a fit's residual vector, from its datasets in order (duck-typed
    ``pdm.inverse.fit.Dataset``: a tracked run contributes x0, y0, x1, y1, ... then heading_0.. heading_{n-1} when its
    heading is used; a summary table one independent residual per fitted value)."""
    block, frame, comp, labels, nf = [], [], [], [], []
    for d in datasets:
        nr = d.n_residuals
        if d.kind == "trajectory":
            b = len(labels)
            n = d.data.n
            block += [b] * nr
            frame += np.repeat(np.arange(n), 2).tolist()
            comp += [0, 1] * n
            if nr > 2 * n:
                frame += list(range(n))
                comp += [2] * n
            labels.append(d.label)
            nf.append(n)
        else:
            block += [-1] * nr
            frame += [0] * nr
            comp += [-1] * nr
    return Layout(block, frame, comp, labels, nf)


# ------------------------------------------------------------------------------------------------ diagnostics
def lag1_autocorrelation(e) -> float:
    """Lag-1 autocorrelation sum(e_t e_{t-1}) / sum(e_t^2) of a series e (T,) after removing its mean; 0 for
    independent residuals (standard error about 1/sqrt(T)), near 1 for a smooth misfit."""
    e = np.asarray(e, dtype=float)
    e = e - e.mean()
    den = float(e @ e)
    return float(e[1:] @ e[:-1] / den) if den > 0 and e.size > 1 else 0.0


def durbin_watson(e) -> float:
    """Durbin-Watson statistic sum((e_t - e_{t-1})^2) / sum(e_t^2) of a series e (T,): about 2 for independent
    residuals, about 2 (1 - rho_1), so near 0 for a smooth misfit."""
    e = np.asarray(e, dtype=float)
    den = float(e @ e)
    return float(np.sum(np.diff(e) ** 2) / den) if den > 0 else 2.0


def diagnostics(r, layout: Layout) -> dict:
    """Residual structure per trajectory: {label: {component: {"lag1": rho_1, "durbin_watson": DW}, "frames": T,
    "structured": bool}} for components x, y (and heading), in frame order. ``r`` (m,) weighted residuals."""
    r = np.asarray(r, dtype=float)
    names = {0: "x", 1: "y", 2: "heading"}
    out = {label: {"frames": layout.n_frames[b], "structured": False} for b, label in enumerate(layout.labels)}
    for b, c, sel in layout.series():
        e = r[sel]
        entry = out[layout.labels[b]]
        entry[names[c]] = {"lag1": lag1_autocorrelation(e), "durbin_watson": durbin_watson(e)}
        entry["structured"] |= structured(e)
    return out


def structured(e) -> bool:
    """The warning rule on one residual series e (T,): lag-1 autocorrelation above both WARN_RHO and
    WARN_SIGMAS / sqrt(T)."""
    return bool(lag1_autocorrelation(e) > max(WARN_RHO, WARN_SIGMAS / math.sqrt(max(np.size(e), 1))))


def structure_warning(diag: dict) -> str | None:
    """A plain-language warning when any trajectory's residuals are correlated in time, else None."""
    bad = []
    for label, entry in diag.items():
        if entry.get("structured"):
            rhos = [entry[c]["lag1"] for c in ("x", "y", "heading") if c in entry]
            dws = [entry[c]["durbin_watson"] for c in ("x", "y", "heading") if c in entry]
            bad.append(f"{label} (lag-1 autocorrelation up to {max(rhos):.2f}, Durbin-Watson down to {min(dws):.2f})")
    if not bad:
        return None
    return (
        "residuals show structure in time: "
        + "; ".join(bad)
        + ". Independent noise gives a lag-1 autocorrelation near 0 and Durbin-Watson near 2: the model does not"
        " describe these data to within their noise (model error), so the plain Gauss-Newton intervals are too"
        " narrow; the intervals reported here are widened for it (the model-form term carries the misfit the"
        " data show), but in benchmarks/fit_coverage.md such fits were off by up to 15%. Check the residual plots"
        " and the model's assumptions (no slip, rigid contact) before using these values."
    )


# -------------------------------------------------------------------------------------------------------- HAC
def _scores(J, r, layout: Layout):
    """Per-frame score vectors g_t = sum over the frame's components of J_tc r_tc: a list per trajectory of (T, n)
    arrays, plus the (k, n) scores of independent residuals."""
    J, r = np.asarray(J, dtype=float), np.asarray(r, dtype=float)
    s = J * r[:, None]
    per_block = []
    for b, T in enumerate(layout.n_frames):
        sel = layout.block == b
        g = np.zeros((T, J.shape[1]))
        np.add.at(g, layout.frame[sel], s[sel])
        per_block.append(g)
    return per_block, s[layout.block < 0]


def bandwidth(scores, rule: str = "andrews") -> int:
    """Bartlett-kernel bandwidth L (number of lags with weight 1 - l/(L+1)) for scores (T, n).

    ``andrews``: Andrews (1991, Econometrica 59:817) AR(1) plug-in: rho_a, sigma_a^2 from an AR(1) fit of each
    score component a, alpha = sum 4 rho^2 sigma^4 / ((1-rho)^6 (1+rho)^2) / sum sigma^4 / (1-rho)^4, L =
    floor(1.1447 (alpha T)^(1/3)), at most T - 1 (a smooth model error gives rho near 1 and so a long bandwidth).
    ``newey-west``: the fixed rule floor(4 (T/100)^(2/9)) (Newey & West 1994)."""
    g = np.asarray(scores, dtype=float)
    T = g.shape[0]
    if rule == "newey-west":
        return int(min(math.floor(4 * (T / 100) ** (2 / 9)), T - 1))
    if rule != "andrews":
        raise ValueError(f"unknown bandwidth rule {rule!r}")
    num = den = 0.0
    for a in range(g.shape[1]):
        y = g[:, a] - g[:, a].mean()
        yy = float(y[:-1] @ y[:-1])
        if yy <= 0:
            continue
        rho = float(np.clip(y[1:] @ y[:-1] / yy, -0.97, 0.97))  # keep alpha finite (rho = 1: a pure trend)
        sig2 = float(np.mean((y[1:] - rho * y[:-1]) ** 2))
        num += 4 * rho**2 * sig2**2 / ((1 - rho) ** 6 * (1 + rho) ** 2)
        den += sig2**2 / (1 - rho) ** 4
    if den <= 0:
        return 0
    return int(min(math.floor(1.1447 * (num / den * T) ** (1 / 3)), T - 1))


def _long_run(g, L: int):
    """Bartlett-weighted long-run sum Gamma_0 + sum_{l=1..L} (1 - l/(L+1)) (Gamma_l + Gamma_l^T) of scores (T, n)
    (not centred: at a least-squares optimum the scores sum to ~0)."""
    S = g.T @ g
    for lag in range(1, L + 1):
        G = g[lag:].T @ g[:-lag]
        S += (1 - lag / (L + 1)) * (G + G.T)
    return S


def _bread(J):
    J = np.asarray(J, dtype=float)
    cs = np.linalg.norm(J, axis=0)
    cs = np.where(cs > 0, cs, 1.0)
    Js = J / cs
    return np.linalg.pinv(Js.T @ Js, rcond=1e-13, hermitian=True) / np.outer(cs, cs)


def hac_covariance(J, r, layout: Layout, rule: str = "andrews", lags: int | None = None):
    """Newey-West HAC covariance of least-squares estimates, (cov (n, n), bandwidths per trajectory).

    cov = m/(m-n) B (sum_trajectories S_b + sum_independent g g^T) B with B = (J^T J)^-1, S_b the Bartlett long-run
    sum of the trajectory's per-frame scores (:func:`_long_run`) at bandwidth ``lags`` or the ``rule``'s
    (:func:`bandwidth`), trajectories independent of each other. Units: those of J's columns (SI)."""
    J, r = np.asarray(J, dtype=float), np.asarray(r, dtype=float)
    m, n = J.shape
    blocks, indep = _scores(J, r, layout)
    S = indep.T @ indep
    used = []
    for g in blocks:
        L = bandwidth(g, rule) if lags is None else min(int(lags), g.shape[0] - 1)
        used.append(L)
        S = S + _long_run(g, L)
    B = _bread(J)
    return m / max(m - n, 1) * B @ S @ B, used


# ------------------------------------------------------------------------------------------------------ AR(1)
RHO_MAX = 0.99  # cap on the estimated lag-1 autocorrelation: a variance factor (1 + rho) / (1 - rho) of at most 199


def _ar1_sum(X, rho: float):
    """sum_{i,j} rho^|i-j| X_i X_j^T for rows X (T, n), in O(T n^2) by the recursion K_t = X_t + rho K_{t-1}
    (sum_t X_t K_t^T counts every pair i <= j once, so the total is that plus its transpose minus the diagonal)."""
    from scipy.signal import lfilter

    X = np.asarray(X, dtype=float)
    K = lfilter([1.0], [1.0, -rho], X, axis=0)
    A = X.T @ K
    return A + A.T - X.T @ X


F_MIN = 0.01  # floor of the visible fraction f of a misfit's variance (a variance factor of at most 100)


def _ar1_plus_noise(e):
    """(v_m, rho, v_n, structured) of a residual series e (T,) modelled as a smooth AR(1) misfit plus white noise:
    gamma_k = v_m rho^k for k >= 1, gamma_0 = v_m + v_n (uncentred autocovariances: a misfit's mean is part of
    it). When the series shows structure (the lag-1 rule of :func:`structure_warning`), rho = gamma_2 / gamma_1 --
    the noise dilutes the lag-1 autocorrelation but not this ratio; otherwise a plain AR(1), rho = gamma_1 /
    gamma_0, with no separate noise."""
    e = np.asarray(e, dtype=float)
    T = e.size
    g0 = float(e @ e) / T
    if T < 4 or g0 <= 0:
        return 0.0, 0.0, g0, False
    g1 = float(e[1:] @ e[:-1]) / T
    g2 = float(e[2:] @ e[:-2]) / T
    if structured(e) and g1 > 0 and g2 > 0:
        rho = float(np.clip(g2 / g1, 0.0, RHO_MAX))
        v_m = min(g1 / max(rho, 1e-12), g0)
        return v_m, rho, g0 - v_m, True
    rho = float(np.clip(g1 / g0, 0.0, RHO_MAX))
    return g0, rho, 0.0, False


def ar1_covariance(J, r, layout: Layout):
    """Parametric sandwich covariance of least-squares estimates for time-correlated residuals, (cov (n, n), the
    largest misfit rho per trajectory).

    Each trajectory component's residual series (x, y, heading, in frame order) is modelled as a smooth AR(1)
    misfit plus white noise (:func:`_ar1_plus_noise`): Omega_c[i, j] = (v_m / f_c) rho^|i-j| + v_n m/(m-n)
    delta_ij, components and trajectories independent, summary-table residuals independent; cov = B (sum_c J_c^T
    Omega_c J_c) B with B = (J^T J)^-1. The fit absorbs the part of a misfit that its parameters can mimic, so the
    residuals show only the fraction f_c = 1 - tr(B J_c^T K J_c) / T_c (K = rho^|i-j|, P = J B J^T the fit's
    projection: f = tr((I - P) K) / tr(K)) of the misfit's variance; dividing by it is the correlated
    generalisation of the m / (m - n) degrees-of-freedom correction (f = (m - n) / m for white residuals).

    Why a parametric model and not only HAC/bootstrap: at a least-squares optimum the scores J^T r sum to zero, so
    any estimate built from the residuals' own cross-products (HAC with a bandwidth near T, a block bootstrap with
    long blocks) collapses exactly when the misfit is smooth and its correlation time long -- the case of a model
    error. This model takes the correlation length and the misfit's share from the residuals and the long-run
    variance from the model: a smooth misfit (rho near 1) widens the interval by up to sqrt((1 + rho) / (1 - rho))
    on its share; independent residuals give the Gauss-Newton covariance back. Chosen over a REML fit of the same
    model (slower, and lower coverage in benchmarks/fit_coverage.md)."""
    J, r = np.asarray(J, dtype=float), np.asarray(r, dtype=float)
    m, n = J.shape
    dof = m / max(m - n, 1)
    B = _bread(J)
    S = np.zeros((n, n))
    rhos = [0.0] * len(layout.labels)
    for b, _, sel in layout.series():
        v_m, rho, v_n, misfit = _ar1_plus_noise(r[sel])
        if misfit:  # its correlation is worth naming
            rhos[b] = max(rhos[b], rho)
        Jc = J[sel]
        A = _ar1_sum(Jc, rho)
        f = max(1.0 - float(np.trace(B @ A)) / sel.size, F_MIN)
        S += (v_m / f) * A + dof * v_n * (Jc.T @ Jc)
    indep = layout.block < 0
    if indep.any():
        Ji = J[indep]
        S += dof * float(np.mean(r[indep] ** 2)) * (Ji.T @ Ji)
    return B @ S @ B, rhos


def block_bootstrap_covariance(J, r, layout: Layout, block_length: int | None = None, n_boot: int = 400, seed=0):
    """Moving-block bootstrap over time, linearised: (cov (n, n), block lengths).

    Each resample rebuilds every trajectory's residual series from blocks of ``block_length`` consecutive frames
    (all components of a frame move together; default: the Andrews bandwidth + 1, at least 2) drawn with
    replacement from the fitted residuals; the fit's response is one Gauss-Newton step
    dx* = -(J^T J)^-1 J^T r* (no refit: the fits are near-linear at these noise levels). Independent residuals are
    resampled one by one. The covariance of dx* over ``n_boot`` resamples times m/(m-n)."""
    J, r = np.asarray(J, dtype=float), np.asarray(r, dtype=float)
    m, n = J.shape
    rng = np.random.default_rng(seed)
    B = _bread(J)
    blocks, _ = _scores(J, r, layout)
    lengths = []
    plans = []
    for b, T in enumerate(layout.n_frames):
        ell = block_length or max(2, bandwidth(blocks[b], "andrews") + 1)
        ell = int(min(ell, T))
        lengths.append(ell)
        sel = np.flatnonzero(layout.block == b)
        # index of each residual by (frame, component) so that a resampled frame brings all of its components
        table = -np.ones((T, 3), dtype=int)
        table[layout.frame[sel], layout.component[sel]] = sel
        plans.append((T, ell, table))
    indep = np.flatnonzero(layout.block < 0)
    draws = np.empty((n_boot, n))
    for k in range(n_boot):
        rs = np.zeros(m)
        for T, ell, table in plans:
            starts = rng.integers(0, T - ell + 1, size=math.ceil(T / ell))
            src = (starts[:, None] + np.arange(ell)[None, :]).ravel()[:T]
            for c in range(3):
                dst = table[:, c]
                ok = dst >= 0
                rs[dst[ok]] = r[table[src, c][ok]]
        if indep.size:
            rs[indep] = r[rng.choice(indep, indep.size)]
        draws[k] = -B @ (J.T @ rs)
    return np.cov(draws, rowvar=False).reshape(n, n) * m / max(m - n, 1), lengths


# -------------------------------------------------------------------------------------------- model form term
def model_form_shift(problem, x, refit: Callable, other: str = "twin", frame_dt: float = 0.002, twin_set=None):
    """See :func:`model_form_refit`; returns its shift dx only."""
    out = model_form_refit(problem, x, refit, other, frame_dt, twin_set)
    return None if out is None else out[0]


def model_form_refit(problem, x, refit: Callable, other: str = "twin", frame_dt: float = 0.002, twin_set=None):
    """The model-form (systematic) term: the shift of the fitted values when the data are replaced by the other
    fidelity level's prediction at the fitted values -- (dx = x_refit - x (n,) SI, the refit's weighted residuals
    (m,)), or None when it cannot be made.

    Every tracked run is re-made, noise-free, by ``other`` (the MuJoCo twin, native backend, with the base
    config's contact settings) at the fitted values and time offset, sampled at the data times; the same problem
    (the fitted model, same structure, so nothing recompiles) is refitted to it from x by ``refit(problem) ->
    FitResult``. |dx| is how much the fitted model's missing physics moves the estimates on an object like this;
    :func:`discrepancy_term` weights it with the others of the contact bracket. ``twin_set``: overrides of the
    twin's settings for the re-made data (one bracket member, e.g. a softer contact). Only tracked runs fitted with an analytical model are
    supported (a summary table or a twin fit returns None)."""
    import dataclasses

    import jax.numpy as jnp

    if problem.model == other or any(d.kind != "trajectory" for d in problem.datasets):
        return None
    x = np.asarray(x, dtype=float)
    names = problem.names
    sets = []
    for d in problem.datasets:
        p = problem.params_at(x, d.overrides)
        dur = float(p.simulation.duration)
        p = replace(p, {**(twin_set or {}), "twin.backend": "mujoco", "simulation.n_frames": round(dur / frame_dt) + 1})
        tau = x[names.index(d.offset)] if d.offset is not None else d.offset_value
        run = d.data
        h, xyz = state_at(p, jnp.asarray(np.clip(run.t - tau, 0.0, None)), other)
        heading = np.asarray(h) if run.heading is not None else None
        sets.append(dataclasses.replace(d, data=TrackedRun(run.t, np.asarray(xyz)[:, :2], heading, run.weight)))
    free = []
    for f, v in zip(problem.free, x):
        lo = f.lower if f.lower is not None else -math.inf
        hi = f.upper if f.upper is not None else math.inf
        v = min(max(v, lo + 1e-9 * (hi - lo if math.isfinite(hi - lo) else 1.0)), hi - 1e-9 * (hi - lo))
        free.append(dataclasses.replace(f, initial=float(v)))
    sub = dataclasses.replace(problem, datasets=sets, free=free, compare=())
    res = refit(sub)
    if not np.all(np.isfinite(res.x)):
        return None
    r = np.asarray(res.residuals, dtype=float) if res.residuals is not None else None
    return np.asarray(res.x, dtype=float) - x, r


def misfit_scale(r, layout: Layout, r_twin) -> float:
    """How many times larger the data's visible misfit is than the one the fitted model leaves on twin-made data:
    sqrt(sum over structured residual series of T v_m / sum r_twin^2), at least 1; 1 when no series is structured
    (the misfit is then below the noise and not measurable) or without the twin refit's residuals. ``r`` the
    fit's weighted residuals (m,), v_m each structured series' misfit variance (:func:`_ar1_plus_noise`),
    ``r_twin`` the weighted residuals of the model-form refit (noise-free: all misfit). The shift the twin
    measures is the bias of the model's discrepancy from the twin; a world that departs further from the model
    (larger misfit) biases it in proportion, so the model-form term is scaled by this ratio."""
    if r_twin is None:
        return 1.0
    r = np.asarray(r, dtype=float)
    seen = 0.0
    for _, _, sel in layout.series():
        v_m, _, _, misfit = _ar1_plus_noise(r[sel])
        if misfit:
            seen += v_m * sel.size
    twin = float(np.sum(np.asarray(r_twin, dtype=float) ** 2))
    if seen <= 0 or twin <= 0:
        return 1.0
    return float(min(max(math.sqrt(seen / twin), 1.0), SCALE_MAX))


SCALE_MAX = 100.0

# The contact bracket of the model-form term (issue 22): the twin re-made at the base config's contact and at
# each end of the ranges a real surface's contact can take (the ranges of benchmarks/fit_coverage.md's random-world
# study: cone pyramidal / elliptic, time step 0.1-2 ms, impratio 1-25, solref time constant 2-20 ms, damping
# ratio 0.3-1.5), one setting at a time. Each member's discrepancy from the fitted model is one basis vector of
# the discrepancy (:func:`discrepancy_term`).
CONTACT_BRACKET = (
    ("base", {}),
    ("cone", None),  # the other friction cone than the base config's
    ("timestep 0.1 ms", {"twin.timestep": 1e-4}),
    ("timestep 2 ms", {"twin.timestep": 2e-3}),
    ("impratio 5", {"twin.impratio": 5.0}),
    ("impratio 25", {"twin.impratio": 25.0}),
    ("solref 2 ms", {"twin.solref_timeconst": 0.002}),
    ("solref 20 ms", {"twin.solref_timeconst": 0.020}),
    ("damping 0.3", {"twin.solref_dampratio": 0.3}),
    ("damping 1.5", {"twin.solref_dampratio": 1.5}),
)
PRIOR_AMPLITUDE = 1.0  # prior standard deviation of each member's amplitude (1: the world may be as far as it)


def bracket_members(base) -> list[tuple[str, dict]]:
    """The :data:`CONTACT_BRACKET` for a base :class:`~pdm.core.params.Params`: (name, twin overrides) with the
    cone member resolved to the cone the base does not use."""
    other = "pyramidal" if str(base.twin.cone) == "elliptic" else "elliptic"
    return [(name, {"twin.cone": other} if ov is None else dict(ov)) for name, ov in CONTACT_BRACKET]


class Discrepancy:
    """The model-form term of :func:`discrepancy_term`: ``covariance`` (n, n) SI, added to the statistical one;
    ``amplitude`` (K,) posterior mean and ``amplitude_sd`` (K,) posterior standard deviations of the members'
    amplitudes; ``noise`` the residual variance (squared sigmas) used as the data's likelihood."""

    def __init__(self, covariance, amplitude, amplitude_sd, noise):
        self.covariance = np.asarray(covariance, dtype=float)
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.amplitude_sd = np.asarray(amplitude_sd, dtype=float)
        self.noise = float(noise)

    @property
    def sd(self):
        """(n,) the term's standard uncertainty per parameter [SI]."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0, None))


def discrepancy_term(shifts, patterns, r, prior_sd: float = PRIOR_AMPLITUDE, n_free: int = 0) -> Discrepancy:
    """A model-form term that the data can shrink: a linear discrepancy model with the bracket members as basis.

    The world's departure from the fitted model is taken as sum_k a_k delta_k, delta_k the k-th member's
    (the twin at one contact setting) departure at the fitted values. Refitting member k's noise-free data moves
    the estimates by ``shifts[k]`` (K, n) SI and leaves the weighted residuals ``patterns[k]`` (K, m): the part of
    delta_k the fit cannot absorb. To first order the data's residuals ``r`` (m,) are then sum_k a_k patterns[k] +
    noise and the estimates are off by sum_k a_k shifts[k]. With a prior a ~ N(0, prior_sd^2 I) (each member a
    plausible world), the posterior of a is N(mu, C): C = (D^T D / v + I / prior_sd^2)^-1, mu = C D^T r / v, D =
    patterns^T (m, K), v the noise variance of the residuals (their mean square after removing D mu, iterated,
    at least 1e-12). The term's covariance is S^T (C + mu mu^T) S (S = shifts): the posterior's mean bias plus its
    spread, so a member the data exclude (a large pattern that is not in r) contributes nothing, a member the data
    cannot see (pattern below the noise) keeps its prior, and a misfit the data show is carried at its size.
    Kennedy & O'Hagan's (2001) discrepancy with a finite basis; first order in the amplitudes."""
    P = np.atleast_2d(np.asarray(patterns, dtype=float))
    r = np.asarray(r, dtype=float)
    return discrepancy_from_gram(shifts, P @ P.T, P @ r, float(r @ r), r.size, n_free, prior_sd)


def discrepancy_from_gram(shifts, gram, proj, rr: float, m: int, n_free: int = 0, prior_sd: float = PRIOR_AMPLITUDE):
    """:func:`discrepancy_term` from the members' pattern Gram matrix ``gram`` = D^T D (K, K), ``proj`` = D^T r
    (K,) and ``rr`` = r^T r of m residuals (all it needs; the coverage study re-weights its records with it)."""
    S = np.atleast_2d(np.asarray(shifts, dtype=float))
    G = np.atleast_2d(np.asarray(gram, dtype=float))
    b = np.asarray(proj, dtype=float)
    K = G.shape[0]
    prior = np.eye(K) / prior_sd**2
    dof = max(m - n_free - K, 1)
    v = max(rr / max(m - n_free, 1), 1e-12)
    for _ in range(3):  # the noise level without the part of the residuals the members explain
        C = np.linalg.inv(G / v + prior)
        mu = C @ b / v
        v = max((rr - 2 * mu @ b + mu @ G @ mu) / dof, 1e-12)
    C = np.linalg.inv(G / v + prior)
    mu = C @ b / v
    cov = S.T @ (C + np.outer(mu, mu)) @ S
    return Discrepancy(cov, mu, np.sqrt(np.clip(np.diag(C), 0, None)), v)


# ------------------------------------------------------------------------------------------ bounded intervals
def _to_u(x, lo, hi):
    if lo is not None and hi is not None:
        return math.log((x - lo) / (hi - x)), (hi - lo) / ((x - lo) * (hi - x))
    if lo is not None:
        return math.log(x - lo), 1.0 / (x - lo)
    if hi is not None:
        return -math.log(hi - x), 1.0 / (hi - x)
    return x, 1.0


def _from_u(u, lo, hi):
    if lo is not None and hi is not None:
        return lo + (hi - lo) / (1.0 + math.exp(-u)) if u > -700 else lo
    if lo is not None:
        return lo + math.exp(min(u, 700.0))
    if hi is not None:
        return hi - math.exp(min(-u, 700.0))
    return u


def bounded_interval(x: float, se: float, lower: float | None, upper: float | None, q: float = 1.96):
    """A (lo, hi) interval of level set by the quantile ``q`` for a value x with standard error se [SI] that never
    crosses the bounds: the Wald interval u +- q se_u in u = log(x - lower) (lower bound only), logit((x - lower) /
    (upper - lower)) (both) or -log(upper - x), with se_u = se du/dx (delta method), mapped back. Unbounded: x +- q
    se. Far from a bound it equals x +- q se to first order; near one it is asymmetric, shorter on the bound's side.
    A value on (or numerically at) a bound gives the one-sided interval from the bound."""
    if not (math.isfinite(x) and math.isfinite(se)):
        return (math.nan, math.nan)
    span = (upper - lower) if lower is not None and upper is not None else max(abs(x), 1.0)
    eps = 1e-12 * span
    at_lo = lower is not None and x - lower <= eps
    at_hi = upper is not None and upper - x <= eps
    if at_lo or at_hi:
        a = lower if at_lo else max(lower if lower is not None else -math.inf, x - q * se)
        b = upper if at_hi else min(upper if upper is not None else math.inf, x + q * se)
        return (float(a), float(b))
    u, du = _to_u(x, lower, upper)
    su = se * du
    return (float(_from_u(u - q * su, lower, upper)), float(_from_u(u + q * su, lower, upper)))


def intervals(values: Sequence[float], cov, bounds: Sequence[tuple], q: float):
    """Per parameter the :func:`bounded_interval` from the diagonal of ``cov`` (n, n)."""
    se = np.sqrt(np.clip(np.diag(np.asarray(cov, dtype=float)), 0, None))
    return [bounded_interval(float(v), float(s), lo, hi, q) for v, s, (lo, hi) in zip(values, se, bounds)], se


# ------------------------------------------------------------------------------------------------ orchestration
METHODS = ("ar1", "hac", "bootstrap", "gauss-newton")
DESCRIPTION = {
    "gauss-newton": "Gauss-Newton covariance s^2 (J^T J)^-1 (independent residuals, correct model assumed)",
    "hac": "Newey-West HAC covariance per trajectory (Bartlett kernel, bandwidth by {bw}: {lags} frames), robust to "
    "time-correlated residuals",
    "bootstrap": "moving-block bootstrap over time (linearised, {nb} resamples, blocks of {lags} frames)",
    "ar1": "sandwich covariance with an AR(1) misfit plus white noise per trajectory component (misfit"
    " correlation from the residuals: {rho}), robust to a smooth model error",
}


def parse_settings(d) -> dict:
    """The ``intervals:`` block of a fit spec -> settings (method, model_form, bandwidth, n_boot) with defaults.
    Raises ValueError naming the bad key (the caller turns it into a ConfigError)."""
    d = dict(d or {})
    out = {"method": "ar1", "model_form": "auto", "contact_factor": 3.0, "bandwidth": "andrews", "n_boot": 400}
    for k, v in d.items():
        if k not in out:
            raise ValueError(f"intervals.{k}: is not an intervals setting ({', '.join(out)})")
        out[k] = v
    if out["method"] not in METHODS:
        raise ValueError(f"intervals.method: {out['method']!r} must be one of {', '.join(METHODS)}")
    if out["model_form"] not in ("auto", "twin", "none", False, None):
        raise ValueError(f"intervals.model_form: {out['model_form']!r} must be auto, twin or none")
    bw = out["bandwidth"]
    if not (bw in ("andrews", "newey-west") or (isinstance(bw, int) and not isinstance(bw, bool) and bw >= 0)):
        raise ValueError(f"intervals.bandwidth: {bw!r} must be andrews, newey-west or a number of frames >= 0")
    out["n_boot"] = int(out["n_boot"])
    try:
        out["contact_factor"] = float(out["contact_factor"])
    except (TypeError, ValueError):
        raise ValueError(f"intervals.contact_factor: {out['contact_factor']!r} must be a number >= 1") from None
    if not out["contact_factor"] >= 1:
        raise ValueError(f"intervals.contact_factor: {out['contact_factor']!r} must be a number >= 1")
    return out


def uncertainty(problem, x, r, J, cov_gn, q: float, refit: Callable | None, settings=None) -> dict:
    """Everything the fit reports about its uncertainty, for free values x (n,) SI at the optimum with weighted
    residuals r (m,), Jacobian J (m, n) [1/SI] and Gauss-Newton covariance cov_gn (n, n); ``q`` the two-sided 95%
    quantile; ``refit(problem) -> FitResult`` for the model-form term (None: none).

    Returns {"method", "description", "covariance" (total, n x n), "stderr" (n,), "ci95" [(lo, hi)] bounded,
    "stderr_statistical" (n,), "model_form": {"other", "shift" (n,)} or None, "diagnostics", "warning",
    "candidates": {name: {"stderr", "ci95"}} for gauss-newton, hac, bootstrap (each without and with the
    model-form term)}."""
    st = parse_settings(settings)
    layout = residual_layout(problem.datasets)
    bounds = [(f.lower, f.upper) for f in problem.free]
    bw = st["bandwidth"]
    lags = bw if isinstance(bw, int) else None
    rule = bw if isinstance(bw, str) else "andrews"
    cov_hac, used = hac_covariance(J, r, layout, rule=rule, lags=lags)
    cov_bs, lengths = block_bootstrap_covariance(
        J, r, layout, block_length=None if lags is None else lags + 1, n_boot=st["n_boot"]
    )
    cov_ar1, rhos = ar1_covariance(J, r, layout)
    stat = {"gauss-newton": np.asarray(cov_gn, dtype=float), "hac": cov_hac, "bootstrap": cov_bs, "ar1": cov_ar1}
    shift_base = legacy = disc = None
    shifts, patterns = {}, {}
    scale = 1.0
    mf = st["model_form"]
    if mf in ("auto", "twin") and refit is not None:
        # The twin re-made at the fitted values in every member of the contact bracket (a real surface's contact
        # is not known) and refitted: each member's shift of the estimates and the residual pattern it leaves.
        for name, ov in bracket_members(problem.base):
            out = model_form_refit(problem, x, refit, twin_set=ov or None)
            if out is None or out[1] is None:
                continue
            shifts[name], patterns[name] = out
        if "base" in shifts:
            shift_base = shifts["base"]
            disc = discrepancy_term(
                np.stack(list(shifts.values())), np.stack(list(patterns.values())), r, n_free=len(x)
            )
            # The previous term (issue 12), kept as a candidate: the largest |shift| over the base contact and its
            # time constant x/÷ contact_factor, scaled by the observed misfit (misfit_scale, >= 1).
            k = st["contact_factor"]
            old = [shift_base]
            if k > 1:
                tc = float(problem.base.twin.solref_timeconst)
                for v in (tc * k, tc / k):
                    sh = model_form_shift(problem, x, refit, twin_set={"twin.solref_timeconst": v})
                    if sh is not None:
                        old.append(sh)
            scale = misfit_scale(r, layout, patterns["base"])
            legacy = np.max(np.abs(np.stack(old)), axis=0) * scale
        if disc is None and mf == "twin":
            raise ValueError(
                "intervals.model_form: twin: the model-form term needs tracked runs, an analytical "
                "fitted model and MuJoCo (pdm._twin)"
            )
    cands = {}
    for name, c in stat.items():
        for suffix, extra in (
            ("", None),
            ("+model-form-base", None if shift_base is None else np.diag(shift_base**2)),
            ("+model-form-solref", None if legacy is None else np.diag(legacy**2)),
            ("+model-form", None if disc is None else disc.covariance),
        ):
            if suffix and extra is None:
                continue
            ci, se = intervals(x, c + (0.0 if extra is None else extra), bounds, q)
            cands[name + suffix] = {"stderr": se.tolist(), "ci95": ci}
    method = st["method"]
    total = stat[method] + (0.0 if disc is None else disc.covariance)
    ci, se = intervals(x, total, bounds, q)
    desc = DESCRIPTION[method].format(
        bw=rule if lags is None else "fixed",
        lags="/".join(map(str, used)) or "-",
        nb=st["n_boot"],
        rho="rho up to " + "/".join(f"{v:.2f}" for v in rhos) if any(v > 0 for v in rhos) else "none found",
    )
    if method == "bootstrap":
        desc = DESCRIPTION[method].format(nb=st["n_boot"], lags="/".join(map(str, lengths)) or "1")
    if disc is not None:
        desc += (
            f"; plus a model-form term: the data re-made by the MuJoCo twin at the fitted values in {len(shifts)}"
            " contact settings (base, other cone, time step, impratio, solref, damping at the ends of their"
            " ranges) and refitted, each shift weighted by how much of its residual pattern the data show"
            " (a linear discrepancy model, prior amplitude 1 per setting)"
        )
    if not layout.labels:
        desc += " (no tracked runs: each residual is its own block, i.e. independent)"
    desc += "; 95% intervals in log/logit space of bounded parameters (never cross a bound)"
    diag = diagnostics(r, layout)
    return {
        "method": method + ("+model-form" if disc is not None else ""),
        "description": desc,
        "covariance": total,
        "stderr": se,
        "ci95": ci,
        "stderr_statistical": np.sqrt(np.clip(np.diag(stat[method]), 0, None)),
        "covariance_statistical": stat[method],
        "model_form": None
        if disc is None
        else {
            "other": f"MuJoCo twin, {len(shifts)} contact settings ({', '.join(shifts)})",
            "shift": disc.sd,
            "shifts": shifts,
            "amplitude": dict(zip(shifts, disc.amplitude.tolist())),
            "amplitude_sd": dict(zip(shifts, disc.amplitude_sd.tolist())),
            "visible": {k: float(v @ v) for k, v in patterns.items()},
            "noise": disc.noise,
            # for re-weighting studies (benchmarks/fit_coverage.py): the members' pattern Gram matrix D^T D (K, K),
            # D^T r (K,) and r^T r
            "gram": np.stack(list(patterns.values())) @ np.stack(list(patterns.values())).T,
            "proj": np.stack(list(patterns.values())) @ np.asarray(r, dtype=float),
            "rr": float(np.asarray(r, dtype=float) @ np.asarray(r, dtype=float)),
            "previous": legacy,
            "previous_scale": scale,
        },
        "diagnostics": diag,
        "warning": structure_warning(diag),
        "bandwidth": used,
        "candidates": cands,
    }


def to_json(unc: dict, names: Sequence[str]) -> dict:
    """The JSON form (SI, by parameter name) of :func:`uncertainty`'s result: method, description, statistical
    standard errors, the model-form shift, the candidates' intervals, diagnostics and the warning."""
    if not unc:
        return {}

    num = json_number

    def by_name(arr):
        return {k: num(v) for k, v in zip(names, arr)}

    mf = unc["model_form"]
    return {
        "method": unc["method"],
        "description": unc["description"],
        "stderr_statistical": by_name(unc["stderr_statistical"]),
        "model_form": None
        if mf is None
        else {
            "other": mf["other"],
            "shift": by_name(mf["shift"]),
            "shifts": {k: by_name(v) for k, v in mf.get("shifts", {}).items()},
            "amplitude": {k: num(v) for k, v in mf.get("amplitude", {}).items()},
            "amplitude_sd": {k: num(v) for k, v in mf.get("amplitude_sd", {}).items()},
            "visible": {k: num(v) for k, v in mf.get("visible", {}).items()},
            "noise": num(mf.get("noise", 1.0)),
            "previous": None if mf.get("previous") is None else by_name(mf["previous"]),
            "previous_scale": num(mf.get("previous_scale", 1.0)),
        },
        "bandwidth_frames": list(unc["bandwidth"]),
        "candidates": {
            c: {"stderr": by_name(v["stderr"]), "ci95": {k: [num(a), num(b)] for k, (a, b) in zip(names, v["ci95"])}}
            for c, v in unc["candidates"].items()
        },
        "diagnostics": unc["diagnostics"],
        "warning": unc["warning"],
    }


def _lines(unc: dict, names, dims, fmt, md: bool) -> list[str]:
    if not unc:
        return []
    b = "**" if md else ""
    out = [f"{b}Intervals{b}: {unc['description']}."]
    mf = unc["model_form"]
    if mf is not None:
        parts = [
            f"{k} {fmt(k, d, abs(float(s)), 3)} (statistical {fmt(k, d, float(ss), 3)})"
            for k, d, s, ss in zip(names, dims, mf["shift"], unc["stderr_statistical"])
        ]
        seen = [k for k, a in mf.get("amplitude", {}).items() if abs(a) > 2 * mf["amplitude_sd"][k]]
        how = f"; the data show the misfit of: {', '.join(seen)}" if seen else ""
        out.append(
            f"{b}Model-form term{b} ({mf['other']}{how}; systematic, added in quadrature): " + "; ".join(parts) + "."
        )
    for label, e in unc["diagnostics"].items():
        cs = [
            f"{c}: lag-1 {e[c]['lag1']:+.2f}, DW {e[c]['durbin_watson']:.2f}" for c in ("x", "y", "heading") if c in e
        ]
        out.append(f"{b}Residual autocorrelation{b} {label} ({e['frames']} frames): " + "; ".join(cs) + ".")
    if unc["warning"]:
        out.append(f"{b}Warning{b}: {unc['warning']}")
    return out


def report_lines(unc: dict, names, dims, fmt) -> list[str]:
    """Markdown paragraphs for the fit report: the interval method, the model-form term, the residual
    autocorrelation per trajectory and the warning (``fmt(name, dim, value, digits)`` formats a value)."""
    out = []
    for line in _lines(unc, names, dims, fmt, md=True):
        out += [line, ""]
    return out


def human_lines(unc: dict, names, dims, fmt) -> list[str]:
    """The same as :func:`report_lines`, as plain lines for the terminal."""
    return _lines(unc, names, dims, fmt, md=False)

"""Uncertainty of a least-squares fit when the model is not the world (``pdm-sim fit``; docs/fit_design.md).

The Gauss-Newton covariance s^2 (J^T J)^-1 assumes independent residuals and a correct model. A rigid rolling model
fitted to a compliant, creeping object (or to the MuJoCo twin) leaves smooth, time-correlated residuals; the
parameters absorb the model error and that covariance reports the noise alone. This module makes the intervals
honest, as pure NumPy/SciPy functions of the fit's residuals r (m,), Jacobian J (m, n) (w.r.t. the SI parameters)
and the layout of the residuals in time; the statistical covariances (AR(1)-misfit sandwich, HAC, block
bootstrap) and the residual diagnostics are :mod:`pdm.inverse.covariance` (re-exported here):

* :func:`model_form_refit` -- the systematic (model-form) term: refit the fitted model to data made by the other
  fidelity level (the MuJoCo twin) at the fitted values, in every contact setting of :data:`CONTACT_BRACKET`;
  :func:`discrepancy_term` weights the members' shifts by how much of each one's residual pattern the data show
  (a linear discrepancy posterior: what the data exclude drops out, what they cannot see keeps its prior, what
  they show is carried); issue 12's term (the largest shift over a solref bracket scaled by :func:`misfit_scale`)
  stays a candidate;
* :func:`bounded_interval` -- intervals computed in a transform space (log above a lower bound, logit between two
  bounds) and mapped back, so that they never cross a bound;
* :func:`uncertainty` -- all of it for one fit, as an :class:`Uncertainty` record (numbers; the report's text is
  :mod:`pdm.report.fit_text`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from ..core.data import TrackedRun
from ..core.jsonsafe import json_number
from ..core.params import replace
from ..models.batch import state_at
from .covariance import (
    F_MIN,
    RHO_MAX,
    WARN_RHO,
    WARN_SIGMAS,
    Layout,
    _ar1_plus_noise,
    _ar1_sum,  # noqa: F401 (reached here by tests/test_fit_stats.py)
    ar1_covariance,
    bandwidth,
    bandwidths,
    block_bootstrap_covariance,
    diagnostics,
    durbin_watson,
    hac_covariance,
    lag1_autocorrelation,
    residual_layout,
    structure_warning,
    structured,
)

__all__ = [
    "CONTACT_BRACKET",
    "F_MIN",
    "METHODS",
    "RHO_MAX",
    "WARN_RHO",
    "WARN_SIGMAS",
    "Candidate",
    "Discrepancy",
    "Layout",
    "ModelForm",
    "Uncertainty",
    "ar1_covariance",
    "bandwidth",
    "bandwidths",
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
    "parse_settings",
    "residual_layout",
    "structure_warning",
    "structured",
    "to_json",
    "uncertainty",
]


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
# each end of the ranges a real surface's contact can take (the ranges of benchmarks/records/fit_coverage.md's random-world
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
    """The ``intervals:`` block of a fit spec -> settings (method, model_form, contact_factor, bandwidth, n_boot,
    candidates) with defaults. ``candidates``: the other methods whose intervals are reported beside the chosen
    one (a list of :data:`METHODS`, or ``all``; default none: only the chosen method, and Gauss-Newton, which
    costs nothing, are computed). Raises ValueError naming the bad key (the caller turns it into a ConfigError)."""
    d = dict(d or {})
    out = {
        "method": "ar1",
        "model_form": "auto",
        "contact_factor": 3.0,
        "bandwidth": "andrews",
        "n_boot": 400,
        "candidates": (),
    }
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
    out["candidates"] = _parse_candidates(out["candidates"])
    out["n_boot"] = int(out["n_boot"])
    try:
        out["contact_factor"] = float(out["contact_factor"])
    except (TypeError, ValueError):
        raise ValueError(f"intervals.contact_factor: {out['contact_factor']!r} must be a number >= 1") from None
    if not out["contact_factor"] >= 1:
        raise ValueError(f"intervals.contact_factor: {out['contact_factor']!r} must be a number >= 1")
    return out


def _parse_candidates(v) -> tuple[str, ...]:
    if v == "all":
        return METHODS
    items = [v] if isinstance(v, str) else v
    if not isinstance(items, list | tuple) or any(c not in METHODS for c in items):
        raise ValueError(f"intervals.candidates: {v!r} must be all or a list of {', '.join(METHODS)}")
    return tuple(items)


class Candidate(NamedTuple):
    """One candidate method's intervals: ``stderr`` (n,) [SI] and ``ci95`` n bounded (lo, hi) [SI]."""

    stderr: list
    ci95: list


@dataclasses.dataclass(frozen=True)
class ModelForm:
    """The model-form (systematic) term of a fit (:func:`discrepancy_term` over the contact bracket), SI per free
    parameter in the fit's order: ``other`` names the data's maker; ``shift`` (n,) the term's standard uncertainty;
    ``shifts`` {member: (n,)} each bracket member's refit shift; ``amplitude`` / ``amplitude_sd`` {member: float}
    the posterior of the members' amplitudes; ``visible`` {member: |pattern|^2} [squared sigmas]; ``noise`` the
    residual variance used [squared sigmas]; ``gram`` (K, K) = D^T D, ``proj`` (K,) = D^T r and ``rr`` = r^T r for
    re-weighting studies (benchmarks/fit_coverage.py); ``previous`` (n,) issue 12's term (largest shift over a solref
    bracket, scaled) or None, and ``previous_scale`` its misfit scale (:func:`misfit_scale`)."""

    other: str
    shift: np.ndarray
    shifts: dict
    amplitude: dict
    amplitude_sd: dict
    visible: dict
    noise: float
    gram: np.ndarray
    proj: np.ndarray
    rr: float
    previous: np.ndarray | None
    previous_scale: float


@dataclasses.dataclass(frozen=True)
class Uncertainty:
    """Everything a fit reports about its uncertainty (SI; n free parameters in the fit's order): ``method`` the
    interval method (with ``+model-form`` when that term is added); ``description`` one sentence on how the intervals
    were made; ``covariance`` (n, n) the total (statistical + model-form); ``stderr`` (n,) and ``ci95`` n bounded
    (lo, hi) from it; ``stderr_statistical`` (n,) and ``covariance_statistical`` (n, n) the method's alone;
    ``model_form`` (:class:`ModelForm` or None); ``diagnostics`` {trajectory label:
    :class:`~pdm.inverse.covariance.TrajectoryDiagnostics`} (:func:`pdm.inverse.covariance.diagnostics`); ``warning`` a sentence
    when residuals show structure in time, else None; ``bandwidth`` the Bartlett bandwidth [frames] per
    trajectory; ``candidates`` {method[+model-form variant]: :class:`Candidate`} for the chosen method, Gauss-Newton
    and those the settings ask for."""

    method: str
    description: str
    covariance: np.ndarray
    stderr: np.ndarray
    ci95: list
    stderr_statistical: np.ndarray
    covariance_statistical: np.ndarray
    model_form: ModelForm | None
    diagnostics: dict  # trajectory label -> pdm.inverse.covariance.TrajectoryDiagnostics
    warning: str | None
    bandwidth: list
    candidates: dict


class _Systematic(NamedTuple):
    """The model-form pieces of :func:`_model_form`: bracket members' ``shifts`` and residual ``patterns``, the
    discrepancy term ``disc`` (None when not made), issue 12's ``legacy`` term and its misfit ``scale``."""

    shifts: dict
    patterns: dict
    disc: Discrepancy | None
    legacy: np.ndarray | None
    scale: float


def _statistical(method: str, J, r, layout: Layout, cov_gn, st: dict, rule: str, lags) -> tuple[np.ndarray, list]:
    """The statistical covariance (n, n) [SI] of one interval method, and what its description names: the block
    lengths per trajectory (bootstrap) or the largest misfit rho per trajectory (ar1); empty for the others."""
    if method == "gauss-newton":
        return np.asarray(cov_gn, dtype=float), []
    if method == "hac":
        return hac_covariance(J, r, layout, rule=rule, lags=lags)[0], []
    if method == "bootstrap":
        return block_bootstrap_covariance(
            J, r, layout, block_length=None if lags is None else lags + 1, n_boot=st["n_boot"]
        )
    return ar1_covariance(J, r, layout)


def _model_form(problem, x, r, layout: Layout, refit: Callable | None, st: dict) -> _Systematic:
    """The model-form term: the twin re-made at the fitted values in every member of the contact bracket (a real
    surface's contact is not known) and refitted -- each member's shift of the estimates and the residual pattern
    it leaves -- weighted by :func:`discrepancy_term`; plus issue 12's term, kept as a candidate."""
    shift_base = legacy = disc = None
    shifts, patterns = {}, {}
    scale = 1.0
    mf = st["model_form"]
    if mf in ("auto", "twin") and refit is not None:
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
                "fitted model and MuJoCo (pdm.models.twin)"
            )
    return _Systematic(shifts, patterns, disc, legacy, scale)


def _candidates(stat: dict, sysm: _Systematic, x, bounds, q: float) -> dict:
    """Each computed method's intervals without and with each model-form variant (base shift, issue 12's, the
    discrepancy term)."""
    base = sysm.shifts.get("base")
    cands = {}
    for name, c in stat.items():
        for suffix, extra in (
            ("", None),
            ("+model-form-base", None if base is None else np.diag(base**2)),
            ("+model-form-solref", None if sysm.legacy is None else np.diag(sysm.legacy**2)),
            ("+model-form", None if sysm.disc is None else sysm.disc.covariance),
        ):
            if suffix and extra is None:
                continue
            ci, se = intervals(x, c + (0.0 if extra is None else extra), bounds, q)
            cands[name + suffix] = Candidate(se.tolist(), ci)
    return cands


def _description(method: str, st: dict, rule: str, lags, used, lengths, rhos, sysm: _Systematic, layout) -> str:
    """The sentence of :attr:`Uncertainty.description`: how the intervals were made."""
    desc = DESCRIPTION[method].format(
        bw=rule if lags is None else "fixed",
        lags="/".join(map(str, used)) or "-",
        nb=st["n_boot"],
        rho="rho up to " + "/".join(f"{v:.2f}" for v in rhos) if any(v > 0 for v in rhos) else "none found",
    )
    if method == "bootstrap":
        desc = DESCRIPTION[method].format(nb=st["n_boot"], lags="/".join(map(str, lengths)) or "1")
    if sysm.disc is not None:
        desc += (
            f"; plus a model-form term: the data re-made by the MuJoCo twin at the fitted values in {len(sysm.shifts)}"
            " contact settings (base, other cone, time step, impratio, solref, damping at the ends of their"
            " ranges) and refitted, each shift weighted by how much of its residual pattern the data show"
            " (a linear discrepancy model, prior amplitude 1 per setting)"
        )
    if not layout.labels:
        desc += " (no tracked runs: each residual is its own block, i.e. independent)"
    return desc + "; 95% intervals in log/logit space of bounded parameters (never cross a bound)"


def _model_form_record(sysm: _Systematic, r) -> ModelForm | None:
    disc, shifts, patterns = sysm.disc, sysm.shifts, sysm.patterns
    if disc is None:
        return None
    D = np.stack(list(patterns.values()))
    r = np.asarray(r, dtype=float)
    return ModelForm(
        other=f"MuJoCo twin, {len(shifts)} contact settings ({', '.join(shifts)})",
        shift=disc.sd,
        shifts=shifts,
        amplitude=dict(zip(shifts, disc.amplitude.tolist())),
        amplitude_sd=dict(zip(shifts, disc.amplitude_sd.tolist())),
        visible={k: float(v @ v) for k, v in patterns.items()},
        noise=disc.noise,
        gram=D @ D.T,
        proj=D @ r,
        rr=float(r @ r),
        previous=sysm.legacy,
        previous_scale=sysm.scale,
    )


def uncertainty(problem, x, r, J, cov_gn, q: float, refit: Callable | None, settings=None) -> Uncertainty:
    """Everything the fit reports about its uncertainty (:class:`Uncertainty`), for free values x (n,) SI at the
    optimum with weighted residuals r (m,), Jacobian J (m, n) [1/SI] and Gauss-Newton covariance cov_gn (n, n);
    ``q`` the two-sided 95% quantile; ``refit(problem) -> FitResult`` for the model-form term (None: none).

    Only the chosen method's statistical covariance is computed (and the free Gauss-Newton one), plus the methods
    ``settings['candidates']`` names: the 400-draw bootstrap runs only when asked for."""
    st = parse_settings(settings)
    layout = residual_layout(problem.datasets)
    bounds = [(f.lower, f.upper) for f in problem.free]
    bw = st["bandwidth"]
    lags = bw if isinstance(bw, int) else None
    rule = bw if isinstance(bw, str) else "andrews"
    method = st["method"]
    used = bandwidths(J, r, layout, rule=rule, lags=lags)
    stat, named = {}, {}
    for name in ("gauss-newton", "hac", "bootstrap", "ar1"):  # the candidates in the order they are reported
        if name == method or name == "gauss-newton" or name in st["candidates"]:
            stat[name], named[name] = _statistical(name, J, r, layout, cov_gn, st, rule, lags)
    lengths, rhos = named.get("bootstrap", []), named.get("ar1", [])
    sysm = _model_form(problem, x, r, layout, refit, st)
    total = stat[method] + (0.0 if sysm.disc is None else sysm.disc.covariance)
    ci, se = intervals(x, total, bounds, q)
    diag = diagnostics(r, layout)
    return Uncertainty(
        method=method + ("+model-form" if sysm.disc is not None else ""),
        description=_description(method, st, rule, lags, used, lengths, rhos, sysm, layout),
        covariance=total,
        stderr=se,
        ci95=ci,
        stderr_statistical=np.sqrt(np.clip(np.diag(stat[method]), 0, None)),
        covariance_statistical=stat[method],
        model_form=_model_form_record(sysm, r),
        diagnostics=diag,
        warning=structure_warning(diag),
        bandwidth=used,
        candidates=_candidates(stat, sysm, x, bounds, q),
    )


def to_json(unc: Uncertainty | None, names: Sequence[str]) -> dict:
    """The JSON form (SI, by parameter name) of :func:`uncertainty`'s result: method, description, statistical
    standard errors, the model-form shift, the candidates' intervals, diagnostics and the warning."""
    if not unc:
        return {}

    num = json_number

    def by_name(arr):
        return {k: num(v) for k, v in zip(names, arr)}

    mf = unc.model_form
    return {
        "method": unc.method,
        "description": unc.description,
        "stderr_statistical": by_name(unc.stderr_statistical),
        "model_form": None
        if mf is None
        else {
            "other": mf.other,
            "shift": by_name(mf.shift),
            "shifts": {k: by_name(v) for k, v in mf.shifts.items()},
            "amplitude": {k: num(v) for k, v in mf.amplitude.items()},
            "amplitude_sd": {k: num(v) for k, v in mf.amplitude_sd.items()},
            "visible": {k: num(v) for k, v in mf.visible.items()},
            "noise": num(mf.noise),
            "previous": None if mf.previous is None else by_name(mf.previous),
            "previous_scale": num(mf.previous_scale),
        },
        "bandwidth_frames": list(unc.bandwidth),
        "candidates": {
            c: {"stderr": by_name(v.stderr), "ci95": {k: [num(a), num(b)] for k, (a, b) in zip(names, v.ci95)}}
            for c, v in unc.candidates.items()
        },
        "diagnostics": {
            label: {
                "frames": d.frames,
                "structured": d.structured,
                **{c: {"lag1": num(v.lag1), "durbin_watson": num(v.durbin_watson)} for c, v in d.components().items()},
            }
            for label, d in unc.diagnostics.items()
        },
        "warning": unc.warning,
    }

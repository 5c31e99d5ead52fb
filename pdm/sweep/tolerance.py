"""Fabrication tolerances: the ``tolerances:`` block of a spec, validated, and its Monte Carlo design (pure).

A tolerance spec is a sweep spec (``base``, ``model``, ``parameters`` with fixed ``value:`` entries, ``outputs``,
``seed``, ``chunk_size``) plus::

    tolerances:                                  # per continuous parameter, about its nominal (base) value
      object.r_small: +/- 0.05 mm                # symmetric: uniform on [nominal - 0.05 mm, nominal + 0.05 mm]
      object.r_big: {distribution: normal, sigma: 0.02 mm}
      object.axle_length: {distribution: triangular, tolerance: 0.5 mm}      # on [-0.5 mm, +0.5 mm], peak at 0
      platform.slope: {distribution: truncnorm, sigma: 0.05 deg, tolerance: 0.1 deg}   # normal cut at +-tolerance
    correlation:                                 # optional: correlation of the normal scores (Gaussian copula)
      - [object.r_small, object.r_big, 0.8]      # two wheels turned on one lathe share a bias
    requirements:                                # what a good object must meet (yield = all of them at once)
      R_max: 1000 mm +/- 10 mm
      slip_margin: "> 0.1"
      t_quarter: "< 4.5 s"
    n_samples: 131072                            # Monte Carlo samples (scrambled Sobol', a power of 2)
    n_paths: 256                                 # trajectories for the path bands (a prefix of the samples)
    sobol_base: 2048                             # SALib Saltelli base N for the total indices (N (D + 2) rows)
    halving_rows: 16384                          # rows per "what if this tolerance were halved" re-evaluation
    max_invalid: 0.01                            # refuse tolerances that make more of the samples invalid

Sampling is scipy's: ``scipy.stats.qmc.Sobol`` (scrambled, seeded) for the uniform scores, a Gaussian copula for the
correlation (normal scores ``z = Phi^-1(u)``, ``z L^T`` with ``L`` the Cholesky factor of the correlation matrix,
back through ``Phi``), then each marginal's ``ppf`` (``scipy.stats.uniform``, ``norm``, ``triang``,
``truncnorm``). scipy rather than chaospy or OpenTURNS: the four marginals and the copula are a few lines of
scipy, which the project already depends on and whose Sobol' sequence the sweeps use; chaospy's polynomial chaos
and OpenTURNS' richer copulas would add a large dependency for nothing this needs.

The table the engine evaluates has three blocks, in this order (:func:`design_table`, :class:`Layout`): the
Monte Carlo samples; a Saltelli design (SALib ``sobol.sample``, no second order) of the same input distribution
for the Sobol' total indices; and, per tolerance, the first ``halving_rows`` Monte Carlo samples with that
parameter's deviation halved (common random numbers: the other deviations are unchanged).
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from ..core.config import MATERIAL_PATH, config_paths, unknown_path_error
from ..core.errors import ConfigError
from ..core.metrics import OUTPUT_DIMENSIONS
from ..core.names import check_choice, did_you_mean
from ..core.params import RULES, field_info, get
from ..core.units import DIMENSIONS, parse_quantity
from .spec import MAX_ROWS, ParamSpec, SweepSpec, build_spec, digest

__all__ = [
    "TOLERANCE_KEYS",
    "Layout",
    "Requirement",
    "Tolerance",
    "ToleranceSpec",
    "build_tolerance_spec",
    "design_table",
    "invalid_fraction",
    "is_tolerance_doc",
    "parse_tolerance_flags",
]

#: Keys a tolerance spec adds to a sweep spec.
TOLERANCE_KEYS = (
    "tolerances",
    "correlation",
    "requirements",
    "n_samples",
    "n_paths",
    "sobol_base",
    "halving_rows",
    "max_invalid",
)
DISTRIBUTIONS = ("uniform", "normal", "triangular", "truncnorm")
DIST_KEYS = ("distribution", "sigma", "tolerance")
DEFAULT_SAMPLES = 1 << 17  # 131,072 >= 10^5 (the default for the rolling model)
DEFAULT_PATHS = 256
DEFAULT_SOBOL_BASE = 2048
DEFAULT_HALVING = 16384
MAX_PATHS = 4096
SYMMETRIC = ("+/-", "±")
_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


@dataclasses.dataclass(frozen=True)
class Tolerance:
    """One toleranced parameter: deviations about ``nominal`` (SI) drawn from ``distribution`` with scale ``sigma``
    (normal, truncnorm) and half-width ``half`` (uniform, triangular, truncnorm's cut)."""

    path: str
    nominal: float
    distribution: str
    sigma: float | None = None
    half: float | None = None
    text: str = ""

    def frozen(self, scale: float = 1.0):
        """The deviation's distribution (a frozen ``scipy.stats`` object, mean 0), its scale multiplied by ``scale``."""
        from scipy import stats

        if self.distribution == "uniform":
            return stats.uniform(loc=-self.half * scale, scale=2 * self.half * scale)
        if self.distribution == "triangular":
            return stats.triang(0.5, loc=-self.half * scale, scale=2 * self.half * scale)
        if self.distribution == "normal":
            return stats.norm(0.0, self.sigma * scale)
        c = self.half / self.sigma
        return stats.truncnorm(-c, c, loc=0.0, scale=self.sigma * scale)

    @property
    def std(self) -> float:
        return float(self.frozen().std())

    @property
    def dim(self) -> str:
        return field_info(self.path)["dim"]


class Requirement(NamedTuple):
    """``metric`` must satisfy ``low <= value <= high`` (an open side is +-inf; ``strict`` for < and >)."""

    metric: str
    low: float
    high: float
    strict: bool
    text: str

    def holds(self, y):
        y = np.asarray(y, dtype=float)
        with np.errstate(invalid="ignore"):
            if self.strict:
                return (y > self.low) & (y < self.high)
            return (y >= self.low) & (y <= self.high)


class Layout(NamedTuple):
    """Row ranges of the evaluated table: Monte Carlo [0, n_mc), Saltelli [n_mc, n_mc + n_sobol), then one
    block of ``n_half`` rows per tolerance (same order as ``ToleranceSpec.tolerances``)."""

    n_mc: int
    n_sobol: int
    n_half: int
    n_tol: int

    @property
    def total(self) -> int:
        return self.n_mc + self.n_sobol + self.n_half * self.n_tol

    def sobol_rows(self) -> slice:
        return slice(self.n_mc, self.n_mc + self.n_sobol)

    def half_rows(self, i: int) -> slice:
        start = self.n_mc + self.n_sobol + i * self.n_half
        return slice(start, start + self.n_half)


@dataclasses.dataclass(frozen=True, eq=False)
class ToleranceSpec:
    """A validated tolerance spec: ``sweep`` the sweep spec that runs its table (its ``parameters`` are the
    toleranced paths, its ``spec_hash`` covers the whole tolerance spec), the tolerances, the correlation of
    their normal scores (D x D), the requirements and the sizes."""

    sweep: SweepSpec
    tolerances: tuple[Tolerance, ...]
    correlation: np.ndarray
    requirements: tuple[Requirement, ...]
    n_samples: int
    n_paths: int
    sobol_base: int
    halving_rows: int
    max_invalid: float

    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(t.path for t in self.tolerances)

    @property
    def nominal(self) -> np.ndarray:
        return np.array([t.nominal for t in self.tolerances])

    @property
    def layout(self) -> Layout:
        d = len(self.tolerances)
        return Layout(self.n_samples, self.sobol_base * (d + 2) if self.sobol_base else 0, self.halving_rows, d)

    def input_covariance(self) -> np.ndarray:
        """Covariance of the deviations (SI^2), for the delta method: each marginal's variance, and the copula's
        normal-score correlation as the product-moment correlation (exact for normal marginals; for the others
        the copula changes it by < 2 %, see docs/tolerances.md)."""
        s = np.array([t.std for t in self.tolerances])
        return self.correlation * np.outer(s, s)


def is_tolerance_doc(doc) -> bool:
    return isinstance(doc, Mapping) and "tolerances" in doc


# ------------------------------------------------------------------------------------------------------- parsing
def _int(field: str, v, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | float) or v != v or v != int(v) or not lo <= v <= hi:
        raise ConfigError(field, v, f"must be an integer from {lo:,d} to {hi:,d}")
    return int(v)


def _parse_tolerance(path: str, body, nominal: float) -> Tolerance:
    field = f"tolerances.{path}"
    if path not in config_paths():
        raise unknown_path_error(field, body, [f"tolerances.{p}" for p in config_paths()])
    if path == MATERIAL_PATH:
        raise ConfigError(field, body, "is categorical (a material name): it cannot have a tolerance")
    if field_info(path)["static"]:
        raise ConfigError(field, body, "is a static (compile-time) setting: it cannot have a tolerance")
    dim = field_info(path)["dim"]
    if isinstance(body, str):
        text = body.strip()
        sym = next((s for s in SYMMETRIC if text.startswith(s)), None)
        if sym is None:
            raise ConfigError(field, body, f"must be '+/- X' (e.g. '+/- {DIMENSIONS[dim][2]}') or a mapping")
        half = parse_quantity(text[len(sym) :].strip(), dim, field)
        if not half > 0:
            raise ConfigError(field, body, "must be positive")
        return Tolerance(path, nominal, "uniform", half=half, text=text)
    if not isinstance(body, Mapping):
        raise ConfigError(field, body, "must be '+/- X' or {distribution: ..., sigma: ... | tolerance: ...}")
    for k in body:
        if k not in DIST_KEYS:
            raise ConfigError(f"{field}.{k}", body[k], f"is not a tolerance key{did_you_mean(str(k), DIST_KEYS)}")
    dist = body.get("distribution", "uniform")
    check_choice(f"{field}.distribution", dist, DISTRIBUTIONS)
    need = {"uniform": ("tolerance",), "triangular": ("tolerance",), "normal": ("sigma",)}.get(
        dist, ("sigma", "tolerance")
    )
    for k in need:
        if k not in body:
            raise ConfigError(field, dict(body), f"distribution {dist} needs {' and '.join(need)}:")
    for k in ("sigma", "tolerance"):
        if k in body and k not in need:
            raise ConfigError(f"{field}.{k}", body[k], f"is not used by distribution {dist}")
    vals = {}
    for k in need:
        vals[k] = parse_quantity(body[k], dim, f"{field}.{k}")
        if not vals[k] > 0:
            raise ConfigError(f"{field}.{k}", body[k], "must be positive")
    text = f"{dist}, " + ", ".join(f"{k} {body[k]}" for k in need)
    return Tolerance(path, nominal, dist, sigma=vals.get("sigma"), half=vals.get("tolerance"), text=text)


def _parse_correlation(raw, paths: tuple[str, ...]) -> np.ndarray:
    d = len(paths)
    c = np.eye(d)
    if raw is None:
        return c
    if not isinstance(raw, list):
        raise ConfigError("correlation", raw, "must be a list of [path, path, rho] entries")
    for i, e in enumerate(raw):
        f = f"correlation[{i}]"
        if not isinstance(e, list) or len(e) != 3:
            raise ConfigError(f, e, "must be [path, path, rho]")
        a, b, rho = e
        for p in (a, b):
            if p not in paths:
                raise ConfigError(f, p, f"is not a toleranced parameter{did_you_mean(str(p), paths)}")
        if a == b:
            raise ConfigError(f, e, "must name two different parameters")
        if isinstance(rho, bool) or not isinstance(rho, int | float) or not -1 <= rho <= 1:
            raise ConfigError(f, rho, "rho must be a number in [-1, 1]")
        ia, ib = paths.index(a), paths.index(b)
        c[ia, ib] = c[ib, ia] = float(rho)
    w = np.linalg.eigvalsh(c)
    if w.min() < -1e-10:
        raise ConfigError("correlation", raw, f"is not positive semi-definite (smallest eigenvalue {w.min():.3g})")
    return c


def _parse_requirement(metric: str, raw) -> Requirement:
    field = f"requirements.{metric}"
    choices = tuple(OUTPUT_DIMENSIONS)
    if metric not in OUTPUT_DIMENSIONS:
        raise ConfigError(field, raw, f"is not a metric (one of {', '.join(choices)}){did_you_mean(metric, choices)}")
    dim = OUTPUT_DIMENSIONS[metric]
    if isinstance(raw, bool) or not isinstance(raw, str | int | float):
        raise ConfigError(field, raw, "must be 'X +/- Y', '< X', '> X', '<= X' or '>= X'")
    if isinstance(raw, int | float):  # a bare number: only meaningful for dimensionless metrics
        raise ConfigError(field, raw, "must be 'X +/- Y', '< X', '> X', '<= X' or '>= X'")
    text = raw.strip()
    for op in ("<=", ">=", "<", ">"):
        if text.startswith(op):
            x = parse_quantity(text[len(op) :].strip(), dim, field)
            lo, hi = (-math.inf, x) if op.startswith("<") else (x, math.inf)
            return Requirement(metric, lo, hi, len(op) == 1, text)
    for sym in SYMMETRIC:
        if sym in text:
            centre, _, width = text.partition(sym)
            c = parse_quantity(centre.strip(), dim, field)
            w = parse_quantity(width.strip(), dim, field)
            if not w > 0:
                raise ConfigError(field, raw, "the +/- width must be positive")
            return Requirement(metric, c - w, c + w, False, text)
    raise ConfigError(field, raw, "must be 'X +/- Y', '< X', '> X', '<= X' or '>= X'")


def parse_tolerance_flags(items) -> dict[str, Any]:
    """``--tolerance PATH=VALUE`` flags -> entries of the ``tolerances:`` block (``VALUE`` as in YAML: '+/- X')."""
    out: dict[str, Any] = {}
    for item in items or ():
        path, sep, value = str(item).partition("=")
        if not sep or not path.strip() or not value.strip():
            raise ConfigError("--tolerance", item, "must be PATH=VALUE, e.g. object.r_small='+/- 0.05 mm'")
        out[path.strip()] = value.strip()
    return out


def _parse_sizes(doc: Mapping, n_tol: int) -> tuple[int, int, int, int, float, int]:
    """(n_samples, n_paths, sobol_base, halving_rows, max_invalid, total): the Monte Carlo size (a power of 2), the
    paths drawn, the Saltelli base (a power of 2, or 0), the rows per halving block, the invalid fraction allowed
    and the whole table's rows (with ``n_tol`` tolerances), at most :data:`MAX_ROWS`."""
    n = doc.get("n_samples", DEFAULT_SAMPLES)
    n = _int("n_samples", n, 2, MAX_ROWS)
    if n & (n - 1):
        lo = 1 << (n.bit_length() - 1)
        raise ConfigError("n_samples", n, f"must be a power of 2 for scrambled Sobol' (e.g. {lo} or {lo * 2})")
    n_paths = _int("n_paths", doc.get("n_paths", min(DEFAULT_PATHS, n)), 0, min(MAX_PATHS, n))
    sobol_base = _int("sobol_base", doc.get("sobol_base", DEFAULT_SOBOL_BASE), 0, MAX_ROWS)
    if sobol_base & (sobol_base - 1):
        raise ConfigError("sobol_base", sobol_base, "must be a power of 2 (SALib's Saltelli design), or 0 for none")
    halving = _int("halving_rows", doc.get("halving_rows", min(DEFAULT_HALVING, n)), 0, n)
    max_invalid = doc.get("max_invalid", 0.01)
    if isinstance(max_invalid, bool) or not isinstance(max_invalid, int | float) or not 0 <= max_invalid <= 1:
        raise ConfigError("max_invalid", max_invalid, "must be a fraction in [0, 1]")
    total = n + sobol_base * (n_tol + 2) + halving * n_tol
    if total > MAX_ROWS:
        raise ConfigError(
            "n_samples", n, f"with the Saltelli and halving blocks makes {total:,d} rows, more than {MAX_ROWS:,d}"
        )
    return n, n_paths, sobol_base, halving, float(max_invalid), total


def build_tolerance_spec(
    doc: Mapping,
    overrides: Mapping[str, Any] | None = None,
    tolerance_flags: Mapping[str, Any] | None = None,
    **kw,
) -> ToleranceSpec:
    """Validate a tolerance spec mapping (see the module docstring); ``kw`` as for
    :func:`pdm.sweep.spec.build_spec` (``root``, ``base_doc``, ``base_path``, ``materials``, ``source``).
    ``tolerance_flags`` (``--tolerance``) add to or replace entries of ``tolerances:``. One-line
    :class:`ConfigError` on bad input; the sizes are bounded before anything is allocated."""
    if not isinstance(doc, Mapping):
        raise ConfigError("spec", doc, "must be a YAML mapping (base, tolerances, requirements, ...)")
    doc = dict(doc)
    if tolerance_flags:
        tol = doc.get("tolerances") or {}
        if not isinstance(tol, Mapping):
            raise ConfigError("tolerances", tol, "must be a mapping: dotted path -> tolerance")
        doc["tolerances"] = {**tol, **tolerance_flags}
    if "method" in doc:
        raise ConfigError("method", doc["method"], "is not used by a tolerance spec (always scrambled Sobol')")
    params = doc.get("parameters") or {}
    if isinstance(params, Mapping):
        for k, v in params.items():
            if not (isinstance(v, Mapping) and set(v) == {"value"}):
                raise ConfigError(f"parameters.{k}", v, "a tolerance spec fixes parameters (value:) only")
    sweep_doc = {k: v for k, v in doc.items() if k not in TOLERANCE_KEYS}
    sweep_doc["method"] = "grid"
    base_spec = build_spec(sweep_doc, overrides, **kw)

    raw_tol = doc.get("tolerances")
    if not isinstance(raw_tol, Mapping) or not raw_tol:
        raise ConfigError(
            "tolerances", raw_tol, "must be a non-empty mapping: dotted path -> '+/- X' or a distribution"
        )

    def nominal(path: str) -> float:
        # only a continuous parameter has a nominal number; _parse_tolerance refuses the rest with one line
        ok = path in config_paths() and path != MATERIAL_PATH and not field_info(path)["static"]
        return float(get(base_spec.base, path)) if ok else 0.0

    tols = tuple(_parse_tolerance(str(p), body, nominal(str(p))) for p, body in raw_tol.items())
    paths = tuple(t.path for t in tols)
    corr = _parse_correlation(doc.get("correlation"), paths)
    raw_req = doc.get("requirements") or {}
    if not isinstance(raw_req, Mapping):
        raise ConfigError("requirements", raw_req, "must be a mapping: metric -> 'X +/- Y' | '< X' | '> X'")
    reqs = tuple(_parse_requirement(str(m), r) for m, r in raw_req.items())
    for r in reqs:  # the yield counts what the run computes: a requirement on a metric left out of outputs
        if r.metric not in base_spec.outputs:
            raise ConfigError(
                f"requirements.{r.metric}",
                raw_req[r.metric],
                f"is not among the spec's outputs ({', '.join(base_spec.outputs)}): add it",
            )
    n, n_paths, sobol_base, halving, max_invalid, total = _parse_sizes(doc, len(tols))

    # The sweep that runs the table: its parameters are the toleranced paths (a custom table), its hash covers the
    # whole tolerance spec (the base point, the tolerances, the sizes).
    pspecs = []
    for t in tols:
        spread = t.half if t.half is not None else 4 * t.sigma
        pspecs.append(ParamSpec(t.path, low=t.nominal - spread, high=t.nominal + spread))
    full_doc = {**base_spec.doc, **{k: v for k, v in doc.items() if k in TOLERANCE_KEYS}}
    full_doc.pop("method", None)
    spec_hash = digest({"sweep": base_spec.spec_hash, "tolerance": {k: full_doc.get(k) for k in TOLERANCE_KEYS}})
    sweep = dataclasses.replace(
        base_spec,
        method="sobol",
        parameters=tuple(pspecs),
        n_samples=total,
        doc=full_doc,
        spec_hash=spec_hash,
    )
    return ToleranceSpec(sweep, tols, corr, reqs, n, n_paths, sobol_base, halving, max_invalid)


# ------------------------------------------------------------------------------------------------------ sampling
def _copula_factor(corr: np.ndarray) -> np.ndarray:
    """``L`` with ``L L^T = corr``: Cholesky, or for a singular (semi-definite) matrix its symmetric square root."""
    try:
        return np.linalg.cholesky(corr)
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(corr)
        return v * np.sqrt(np.clip(w, 0, None))


def deviations(tspec: ToleranceSpec, u: np.ndarray) -> np.ndarray:
    """Uniform scores ``u`` (n, D) in (0, 1) -> deviations from nominal (n, D), SI: Gaussian copula with the
    spec's correlation, then each marginal's ``ppf``."""
    from scipy.stats import norm

    u = np.clip(np.asarray(u, dtype=float), 1e-12, 1 - 1e-12)
    if not np.allclose(tspec.correlation, np.eye(len(tspec.tolerances))):
        u = norm.cdf(norm.ppf(u) @ _copula_factor(tspec.correlation).T)
        u = np.clip(u, 1e-12, 1 - 1e-12)
    return np.stack([t.frozen().ppf(u[:, i]) for i, t in enumerate(tspec.tolerances)], axis=1)


def mc_scores(tspec: ToleranceSpec, n: int | None = None, seed: int | None = None) -> np.ndarray:
    """``n`` scrambled Sobol' points (n, D) in (0, 1) (``scipy.stats.qmc.Sobol``, seeded by the spec's seed)."""
    from scipy.stats import qmc

    n = tspec.n_samples if n is None else n
    seed = tspec.sweep.seed if seed is None else seed
    eng = qmc.Sobol(len(tspec.tolerances), scramble=True, seed=seed)
    m = (max(n, 2) - 1).bit_length()  # the smallest power of 2 >= n
    return eng.random_base2(m)[:n]


def salib_problem(tspec: ToleranceSpec) -> dict:
    """SALib's problem over the independent uniform scores of the tolerances."""
    return {"num_vars": len(tspec.tolerances), "names": list(tspec.paths), "bounds": [[0.0, 1.0]] * len(tspec.paths)}


def design_table(tspec: ToleranceSpec) -> dict[str, np.ndarray]:
    """The whole table (path -> (Layout.total,) SI values): Monte Carlo, Saltelli, halving blocks
    (:class:`Layout`). Deterministic for a spec (the seed), so a resumed run finds the same table."""
    lay = tspec.layout
    dev = deviations(tspec, mc_scores(tspec))
    blocks = [dev]
    if lay.n_sobol:
        from SALib.sample import sobol as salib_sobol

        u = salib_sobol.sample(
            salib_problem(tspec), tspec.sobol_base, calc_second_order=False, scramble=True, seed=tspec.sweep.seed + 1
        )
        blocks.append(deviations(tspec, u))
    for i in range(lay.n_tol):
        h = dev[: lay.n_half].copy()
        h[:, i] *= 0.5  # this tolerance halved, the other deviations the same samples (common random numbers)
        blocks.append(h)
    table = np.concatenate(blocks, axis=0)
    return {p: tspec.nominal[i] + table[:, i] for i, p in enumerate(tspec.paths)}


def invalid_fraction(tspec: ToleranceSpec, cols: Mapping[str, np.ndarray]) -> list[tuple[str, float, str]]:
    """Per validity rule of :data:`pdm.core.params.RULES` that a toleranced column touches: (path, fraction of the
    Monte Carlo samples that break it, the rule's text), largest first. NumPy (before any work)."""
    n = tspec.n_samples
    out = []
    base = tspec.sweep.base
    for rule in RULES:
        if not set(rule.paths) & set(cols):
            continue
        vals = [np.asarray(cols[q][:n]) if q in cols else np.asarray(float(get(base, q))) for q in rule.paths]
        with np.errstate(invalid="ignore"):
            ok = np.broadcast_to(np.asarray(rule.test(*vals)), (n,))
        frac = 1.0 - float(np.mean(ok))
        if frac > 0:
            text = rule.text.format(*rule.paths)
            out.append((next(q for q in rule.paths if q in cols), frac, text))
    return sorted(out, key=lambda r: -r[1])


def check_invalid(tspec: ToleranceSpec, cols: Mapping[str, np.ndarray]) -> list[tuple[str, float, str]]:
    """Refuse (one line) tolerances that make more than ``max_invalid`` of the samples invalid; return the rules
    broken by fewer (their rows are counted as 'invalid', never dropped)."""
    bad = invalid_fraction(tspec, cols)
    if bad and bad[0][1] > tspec.max_invalid:
        path, frac, text = bad[0]
        t = next(t for t in tspec.tolerances if t.path == path)
        raise ConfigError(
            f"tolerances.{path}",
            t.text,
            f"makes {frac:.1%} of the samples invalid ({path} {text}); at most {tspec.max_invalid:.1%} allowed "
            "(max_invalid:)",
        )
    return bad


def at_point(tspec: ToleranceSpec, values: Mapping[str, float]) -> ToleranceSpec:
    """The same tolerances about another design point: ``values`` (path -> SI) replace base parameters, and the
    tolerances' nominal values follow (a robust design's candidate, or the nominal design's result)."""
    from ..core.params import replace

    base = replace(tspec.sweep.base, {k: float(v) for k, v in values.items()})
    tols = tuple(dataclasses.replace(t, nominal=float(get(base, t.path))) for t in tspec.tolerances)
    sweep = dataclasses.replace(
        tspec.sweep,
        base=base,
        parameters=tuple(
            dataclasses.replace(
                p, low=p.low - tspec.nominal[i] + tols[i].nominal, high=p.high - tspec.nominal[i] + tols[i].nominal
            )
            for i, p in enumerate(tspec.sweep.parameters)
        ),
    )
    return dataclasses.replace(tspec, sweep=sweep, tolerances=tols)

"""Covariances of least-squares estimates when the residuals are correlated in time, and the diagnostics that tell
(pure NumPy/SciPy functions of a fit's residuals r (m,), Jacobian J (m, n) w.r.t. the SI parameters, and the layout
of the residuals in time; :mod:`pdm.inverse.stats` combines them into a fit's intervals):

* :func:`residual_layout` -- which trajectory, frame and component each residual belongs to;
* :func:`diagnostics` -- lag-1 autocorrelation and Durbin-Watson per trajectory and component, with a plain warning
  rule (:func:`structure_warning`);
* :func:`ar1_covariance` (the fit's default) -- a sandwich covariance with each residual series modelled as a smooth
  AR(1) misfit plus white noise, its misfit variance corrected for the part the fit absorbed;
* :func:`hac_covariance` -- the Newey-West (Bartlett-kernel HAC) sandwich covariance, per trajectory, with the
  bandwidth rule of :func:`bandwidth` (Andrews' AR(1) plug-in, or Newey-West's fixed rule);
* :func:`block_bootstrap_covariance` -- a moving-block bootstrap over time of the residuals, linearised (one
  Gauss-Newton step per resample, so it costs no refits).

No statsmodels dependency: the HAC estimator is 20 lines and is checked against a hand computation (and against
statsmodels' ``cov_hac`` when that package is installed) in ``tests/test_fit_stats.py``; statsmodels has no
estimator of the AR(1)-misfit-plus-noise sandwich, whose O(T n^2) Toeplitz sum is checked there against the dense
product.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = [
    "F_MIN",
    "RHO_MAX",
    "WARN_RHO",
    "WARN_SIGMAS",
    "Layout",
    "SeriesStats",
    "TrajectoryDiagnostics",
    "ar1_covariance",
    "bandwidth",
    "bandwidths",
    "block_bootstrap_covariance",
    "diagnostics",
    "durbin_watson",
    "hac_covariance",
    "lag1_autocorrelation",
    "residual_layout",
    "structure_warning",
    "structured",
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


class SeriesStats(NamedTuple):
    """The time structure of one residual series: lag-1 autocorrelation (about 0 for independent residuals) and
    the Durbin-Watson statistic (about 2 (1 - rho_1))."""

    lag1: float
    durbin_watson: float


class TrajectoryDiagnostics(NamedTuple):
    """One trajectory's residual structure: its frame count, whether any component is structured (the rule of
    :func:`structured`) and the statistics of each component (None where the data have no such component)."""

    frames: int
    structured: bool
    x: SeriesStats | None = None
    y: SeriesStats | None = None
    heading: SeriesStats | None = None

    def components(self) -> dict[str, SeriesStats]:
        """The components present, in the order x, y, heading."""
        return {c: v for c in ("x", "y", "heading") if (v := getattr(self, c)) is not None}


def diagnostics(r, layout: Layout) -> dict[str, TrajectoryDiagnostics]:
    """Residual structure per trajectory label (:class:`TrajectoryDiagnostics`) for components x, y (and heading),
    in frame order. ``r`` (m,) weighted residuals."""
    r = np.asarray(r, dtype=float)
    names = {0: "x", 1: "y", 2: "heading"}
    comps: dict[str, dict] = {label: {} for label in layout.labels}
    flagged = dict.fromkeys(layout.labels, False)
    for b, c, sel in layout.series():
        e = r[sel]
        label = layout.labels[b]
        comps[label][names[c]] = SeriesStats(lag1_autocorrelation(e), durbin_watson(e))
        flagged[label] |= structured(e)
    return {
        label: TrajectoryDiagnostics(int(layout.n_frames[b]), bool(flagged[label]), **comps[label])
        for b, label in enumerate(layout.labels)
    }


def structured(e) -> bool:
    """The warning rule on one residual series e (T,): lag-1 autocorrelation above both WARN_RHO and
    WARN_SIGMAS / sqrt(T)."""
    return bool(lag1_autocorrelation(e) > max(WARN_RHO, WARN_SIGMAS / math.sqrt(max(np.size(e), 1))))


def structure_warning(diag: dict[str, TrajectoryDiagnostics]) -> str | None:
    """A plain-language warning when any trajectory's residuals are correlated in time, else None."""
    bad = []
    for label, entry in diag.items():
        if entry.structured:
            rhos = [v.lag1 for v in entry.components().values()]
            dws = [v.durbin_watson for v in entry.components().values()]
            bad.append(f"{label} (lag-1 autocorrelation up to {max(rhos):.2f}, Durbin-Watson down to {min(dws):.2f})")
    if not bad:
        return None
    return (
        "residuals show structure in time: "
        + "; ".join(bad)
        + ". Independent noise gives a lag-1 autocorrelation near 0 and Durbin-Watson near 2: the model does not"
        " describe these data to within their noise (model error), so the plain Gauss-Newton intervals are too"
        " narrow; the intervals reported here are widened for it (the model-form term carries the misfit the"
        " data show), but in benchmarks/records/fit_coverage.md such fits were off by up to 15%. Check the residual plots"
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


def bandwidths(J, r, layout: Layout, rule: str = "andrews", lags: int | None = None) -> list[int]:
    """The Bartlett bandwidth per trajectory that :func:`hac_covariance` uses (``lags`` capped at T - 1, else the
    ``rule``'s :func:`bandwidth` of the trajectory's per-frame scores), without the covariance itself."""
    blocks, _ = _scores(J, r, layout)
    return [bandwidth(g, rule) if lags is None else min(int(lags), g.shape[0] - 1) for g in blocks]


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
    model (slower, and lower coverage in benchmarks/records/fit_coverage.md)."""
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

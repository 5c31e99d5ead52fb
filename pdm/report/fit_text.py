"""The text of a fit's uncertainty for people: the markdown paragraphs of ``report.md`` and the terminal lines of
``pdm-sim fit`` (the interval method, the model-form term, the residual autocorrelation per trajectory and the
warning), from the :class:`~pdm.inverse.stats.Uncertainty` record; values through the caller's ``fmt(name, dim,
value, digits)`` (display units of core.units)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ..inverse.stats import Uncertainty

__all__ = ["human_lines", "report_lines"]


def _lines(unc: Uncertainty | None, names: Sequence[str], dims: Sequence[str], fmt: Callable, md: bool) -> list[str]:
    if not unc:
        return []
    b = "**" if md else ""
    out = [f"{b}Intervals{b}: {unc.description}."]
    mf = unc.model_form
    if mf is not None:
        parts = [
            f"{k} {fmt(k, d, abs(float(s)), 3)} (statistical {fmt(k, d, float(ss), 3)})"
            for k, d, s, ss in zip(names, dims, mf.shift, unc.stderr_statistical)
        ]
        seen = [k for k, a in mf.amplitude.items() if abs(a) > 2 * mf.amplitude_sd[k]]
        how = f"; the data show the misfit of: {', '.join(seen)}" if seen else ""
        out.append(
            f"{b}Model-form term{b} ({mf.other}{how}; systematic, added in quadrature): " + "; ".join(parts) + "."
        )
    for label, e in unc.diagnostics.items():
        cs = [f"{c}: lag-1 {v.lag1:+.2f}, DW {v.durbin_watson:.2f}" for c, v in e.components().items()]
        out.append(f"{b}Residual autocorrelation{b} {label} ({e.frames} frames): " + "; ".join(cs) + ".")
    if unc.warning:
        out.append(f"{b}Warning{b}: {unc.warning}")
    return out


def report_lines(unc: Uncertainty | None, names, dims, fmt) -> list[str]:
    """Markdown paragraphs for the fit report: the interval method, the model-form term, the residual
    autocorrelation per trajectory and the warning (``fmt(name, dim, value, digits)`` formats a value)."""
    out = []
    for line in _lines(unc, names, dims, fmt, md=True):
        out += [line, ""]
    return out


def human_lines(unc: Uncertainty | None, names, dims, fmt) -> list[str]:
    """The same as :func:`report_lines`, as plain lines for the terminal."""
    return _lines(unc, names, dims, fmt, md=False)

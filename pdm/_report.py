"""Sensitivity of a sweep and its report: ``pdm-sim sensitivity SPEC.yaml`` and ``pdm-sim report DIR``.

``sensitivity`` runs (or resumes) the sweep, then adds to its results folder:

* ``grad.<output>.<param>`` and ``elasticity.<output>.<param>`` columns in ``summary.parquet``/``summary.csv``
  (and as variables in ``grid.nc`` for grid sweeps) -- forward-mode AD at every combination;
* ``base_sensitivity.csv`` -- every output's derivative and elasticity w.r.t. every continuous parameter at the
  spec's base point (the tornado chart);
* ``sobol.csv`` or ``morris.csv`` -- global indices with confidence intervals (SALib) when asked for;
* ``paths.parquet`` -- the small wheel's path for a few chosen combinations (the report draws them).

``report`` reads only those files (no number is retyped or recomputed) and writes one self-contained HTML file
with embedded PNG figures, plus the PNGs beside it. Files are written atomically.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import time
from pathlib import Path

import numpy as np

from ._units import ConfigError

__all__ = ["register_cli", "run_sensitivity", "write_report"]

#: Outputs shown in the report, in this order, with display unit and factor from SI.
SHOW = {
    "t_quarter": ("s", 1.0, "t_quarter (time to turn by 90 deg)"),
    "R_max": ("mm", 1e3, "R_max (largest distance from P)"),
    "d_max": ("mm", 1e3, "d_max (deviation from the eq. (7) circle)"),
    "R": ("mm", 1e3, "R (eq. 7)"),
    "slip_margin": ("", 1.0, "slip margin (mu_static - mu_required)"),
    "mu_required_max": ("", 1.0, "mu_required_max"),
    "a0": ("m/s^2", 1.0, "a0 (initial acceleration)"),
}
#: Parameter display: SI -> display factor and unit, by the parameter's dimension.
_DIM_DISPLAY = {"length": ("mm", 1e3), "angle": ("deg", 180 / math.pi), "time": ("s", 1.0), "mass": ("kg", 1.0)}
N_PATHS = 4


def _param_display(path: str):
    from ._params import field_info

    try:
        dim = field_info(path).get("dim", "")
    except KeyError:
        dim = ""
    unit, f = _DIM_DISPLAY.get(dim, ("", 1.0))
    return unit, f


def _atomic_bytes(path: Path, data: bytes | str):
    from ._cli import atomic_write

    atomic_write(path, data)


def _write_table(out: Path, df):
    """summary.parquet and summary.csv, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), buf)
    _atomic_bytes(out / "summary.parquet", buf.getvalue())
    _atomic_bytes(out / "summary.csv", df.to_csv(index=False))


# ------------------------------------------------------------------------------------------------ sensitivity
def _choose_paths(df, spec, k=N_PATHS) -> list[int]:
    """A few combinations to draw: the extremes of t_quarter and of R_max among the valid rows."""
    ok = df[df["status"].isin(["ok", "slips"])] if "status" in df else df
    if ok.empty:
        return []
    picks = []
    for col in ("t_quarter", "R_max"):
        if col in ok:
            v = ok[col].replace([np.inf, -np.inf], np.nan).dropna()
            if len(v):
                picks += [int(ok.loc[v.idxmin(), "sample"]), int(ok.loc[v.idxmax(), "sample"])]
    picks += [int(ok["sample"].iloc[len(ok) // 2])]
    seen = []
    for s in picks:
        if s not in seen:
            seen.append(s)
    return seen[:k]


def _paths_table(spec, table, samples):
    """Trajectories (small wheel centre, mm) of the chosen samples under the spec's model."""
    import pandas as pd

    from ._models import simulate
    from ._params import replace
    from ._sweep import MATERIAL_PATH

    frames = []
    for s in samples:
        row = table[table["sample"] == s].iloc[0]
        upd = {c: float(row[c]) for c in spec.numeric_columns if c != MATERIAL_PATH}
        p = replace(spec.base, upd)
        model = spec.model if spec.model != "twin" else "rolling"
        tr = simulate(p, model)
        xy = np.asarray(tr.small_center)
        frames.append(
            pd.DataFrame(
                {
                    "sample": s,
                    "model": model,
                    "t": np.asarray(tr.t),
                    "x_mm": xy[:, 0] * 1e3,
                    "y_mm": xy[:, 1] * 1e3,
                    "heading_deg": np.degrees(np.asarray(tr.theta)),
                    "R_mm": float(row["R"]) * 1e3 if "R" in row else np.nan,
                }
            )
        )
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _base_sensitivity(spec):
    """Derivatives and elasticities of every output w.r.t. every continuous physical parameter at the base."""
    import pandas as pd

    from ._params import batch, get, leaf_paths
    from ._sensitivity import DIFFERENTIABLE_OUTPUTS, local_sensitivity

    model = spec.model
    wrt = [p for p in leaf_paths() if not p.startswith(("twin.", "simulation."))]
    if model == "twin":
        wrt = [p for p in wrt if p in ("platform.slope", "object.r_small", "object.r_big", "contact.mu_static")]
    b, axes = batch(spec.base, {"platform.slope": [float(spec.base.platform.slope)]})
    cols = local_sensitivity(b, axes, model, DIFFERENTIABLE_OUTPUTS, wrt)
    rows = []
    for o in DIFFERENTIABLE_OUTPUTS:
        for w in wrt:
            if f"grad.{o}.{w}" in cols:
                rows.append(
                    {
                        "output": o,
                        "parameter": w,
                        "value": float(np.asarray(get(spec.base, w))),
                        "grad": float(cols[f"grad.{o}.{w}"][0]),
                        "elasticity": float(cols[f"elasticity.{o}.{w}"][0]),
                    }
                )
    return pd.DataFrame(rows)


def run_sensitivity(spec_path, out=None, overrides=None, resume=False, scheduler=None, progress=True) -> Path:
    """Run the sweep of ``spec_path`` (resumable), then its local and global sensitivity; returns the folder."""
    from ._sweep import load_spec, run_sweep

    spec = load_spec(spec_path, overrides)
    out = Path(out) if out else Path("results") / spec.name
    df = run_sweep(spec, out=out, resume=resume, scheduler=scheduler, progress=progress)
    add_sensitivity(out, spec, df, progress=progress)
    return out


def add_sensitivity(out: Path, spec, df=None, progress=True):
    """Add the sensitivity products of ``spec`` to the finished sweep in ``out`` (see the module docstring)."""
    import pandas as pd

    from ._sensitivity import DIFFERENTIABLE_OUTPUTS, global_indices, local_sensitivity
    from ._sweep import expand_spec, load_results

    out = Path(out)
    if df is None:
        df = load_results(out)
    sens = dict(spec.sensitivity or {"local": True})
    t0 = time.perf_counter()
    outputs = tuple(sens.get("outputs") or [o for o in spec.outputs if o in DIFFERENTIABLE_OUTPUTS])
    info = {"local": False, "global": None, "outputs": list(outputs)}
    if sens.get("local", True):
        exp = expand_spec(spec)
        wrt = list(sens.get("with_respect_to") or [c for c in spec.numeric_columns if c in spec.swept_paths])
        if progress:
            print(f"local sensitivity: {len(df):,d} rows x {len(wrt)} parameters ...", flush=True)
        cols = local_sensitivity(exp.params, exp.in_axes, spec.model, outputs, wrt)
        order = np.argsort(exp.table["sample"].to_numpy())
        df = df.sort_values("sample").reset_index(drop=True)
        extra = pd.DataFrame({k: np.asarray(v)[order] for k, v in cols.items()})
        df = pd.concat([df.drop(columns=[c for c in extra.columns if c in df.columns]), extra], axis=1)
        _write_table(out, df)
        if (out / "grid.nc").exists():
            _add_grid_vars(out, spec, df, list(extra.columns))
        info["local"] = True
        info["with_respect_to"] = wrt
    base = _base_sensitivity(spec)
    _atomic_bytes(out / "base_sensitivity.csv", base.to_csv(index=False))
    method = sens.get("global")
    if method:
        if progress:
            print(f"global sensitivity ({method}) ...", flush=True)
        method, rows = global_indices(spec, method=method, outputs=outputs)
        _atomic_bytes(out / f"{method}.csv", rows.to_csv(index=False))
        info["global"] = method
    paths = _paths_table(spec, df, _choose_paths(df, spec))
    if len(paths):
        import pyarrow as pa
        import pyarrow.parquet as pq

        buf = io.BytesIO()
        pq.write_table(pa.Table.from_pandas(paths, preserve_index=False), buf)
        _atomic_bytes(out / "paths.parquet", buf.getvalue())
    man_path = out / "manifest.json"
    man = json.loads(man_path.read_text()) if man_path.exists() else {}
    info["seconds"] = round(time.perf_counter() - t0, 3)
    man["sensitivity_results"] = info
    _atomic_bytes(man_path, json.dumps(man, indent=2, default=str))
    if progress:
        print(f"sensitivity written to {out} in {info['seconds']:.1f} s", flush=True)
    return df


def _add_grid_vars(out: Path, spec, df, columns):
    """Add derivative columns to ``grid.nc`` (dimensions = the swept parameters, in spec order, as the sweep
    wrote them; ``df`` is in sample = C order), replacing the file atomically."""
    import xarray as xr

    from ._sweep import _netcdf_engine

    engine = _netcdf_engine()
    with xr.open_dataset(out / "grid.nc", engine=engine) as ds:
        ds = ds.load()
    dims, shape = list(spec.swept_paths), spec.grid_shape()
    for c in columns:
        ds[c] = (dims, np.asarray(df[c], dtype=float).reshape(shape))
    _atomic_bytes(out / "grid.nc", bytes(ds.to_netcdf(engine=engine)))


# ------------------------------------------------------------------------------------------------------ report
def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


class _Figures:
    """Collects figures: each saved as PNG beside the report and embedded as base64."""

    def __init__(self, folder: Path, stem: str):
        self.folder, self.stem, self.items = folder, stem, []

    def add(self, fig, name: str, caption: str):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
        data = buf.getvalue()
        fname = f"{self.stem}_{name}.png"
        _atomic_bytes(self.folder / fname, data)
        self.items.append((fname, caption, base64.b64encode(data).decode()))
        _mpl().close(fig)
        return len(self.items) - 1


def _label(path: str) -> str:
    unit, _ = _param_display(path)
    return f"{path} [{unit}]" if unit else path


def _out_label(o: str) -> str:
    unit, _, name = SHOW.get(o, ("", 1.0, o))
    return f"{name} [{unit}]" if unit else name


def _numeric_swept(spec, df):
    return [p.path for p in spec.parameters if p.path in df and p.path != "object.material"]


def _fig_1d(figs, df, spec, outputs, x):
    plt = _mpl()
    _ux, fx = _param_display(x)
    d = df.sort_values(x)
    n = len(outputs)
    fig, axs = plt.subplots(2, n, figsize=(3.6 * n, 6.4), squeeze=False)
    for j, o in enumerate(outputs):
        _, fo, _ = SHOW.get(o, ("", 1.0, o))
        a = axs[0, j]
        a.plot(d[x] * fx, d[o] * fo, "o-", ms=3)
        if "slips" in d and d["slips"].any():
            s = d[d["slips"].astype(bool)]
            a.plot(s[x] * fx, s[o] * fo, "rx", label="slips")
            a.legend(fontsize=7)
        a.set_xlabel(_label(x))
        a.set_title(_out_label(o), fontsize=9)
        a = axs[1, j]
        col = f"elasticity.{o}.{x}"
        if col in d:
            a.plot(d[x] * fx, d[col], "o-", ms=3, color="tab:green")
            a.axhline(0, color="k", lw=0.5)
            a.set_title(f"elasticity d ln({o}) / d ln({x.split('.')[-1]})", fontsize=9)
        a.set_xlabel(_label(x))
    fig.tight_layout()
    figs.add(fig, f"1d_{x.replace('.', '_')}", f"Each output and its elasticity against {x} (1-D sweep).")


def _fig_maps(figs, df, spec, outputs, x, y):
    """Heatmaps of each output and of its derivatives, with the no-slip boundary (slip_margin = 0)."""
    plt = _mpl()
    _ux, fx = _param_display(x)
    _uy, fy = _param_display(y)
    piv = lambda col: df.pivot_table(index=y, columns=x, values=col, aggfunc="first")  # noqa: E731
    margin = piv("slip_margin") if "slip_margin" in df else None

    def boundary(a, X, Y):
        if margin is not None and np.nanmin(margin.values) < 0 < np.nanmax(margin.values):
            cs = a.contour(X, Y, margin.values, levels=[0.0], colors="white", linewidths=2.0)
            a.clabel(cs, fmt={0.0: "no-slip boundary"}, fontsize=7)

    for o in outputs:
        _, fo, _ = SHOW.get(o, ("", 1.0, o))
        grads = [c for c in (f"grad.{o}.{x}", f"grad.{o}.{y}") if c in df]
        ncol = 1 + len(grads)
        fig, axs = plt.subplots(1, ncol, figsize=(5.2 * ncol, 4.2), squeeze=False)
        t = piv(o)
        X, Y = np.meshgrid(t.columns.to_numpy() * fx, t.index.to_numpy() * fy)
        a = axs[0, 0]
        im = a.pcolormesh(X, Y, t.values * fo, shading="auto", cmap="viridis")
        fig.colorbar(im, ax=a, label=_out_label(o))
        boundary(a, X, Y)
        a.set_xlabel(_label(x))
        a.set_ylabel(_label(y))
        a.set_title(_out_label(o), fontsize=10)
        for k, g in enumerate(grads):
            wrt = g.split(".", 2)[2]
            uw, fw = _param_display(wrt)
            uo = SHOW.get(o, ("", 1.0, o))[0]
            a = axs[0, k + 1]
            vals = piv(g).values * fo / fw  # derivative in display units: (output unit) per (param unit)
            lim = np.nanmax(np.abs(vals)) or 1.0
            im = a.pcolormesh(X, Y, vals, shading="auto", cmap="RdBu_r", vmin=-lim, vmax=lim)
            fig.colorbar(im, ax=a, label=f"d {o} / d {wrt.split('.')[-1]} [{uo or '1'}/{uw or '1'}]")
            boundary(a, X, Y)
            a.set_xlabel(_label(x))
            a.set_ylabel(_label(y))
            a.set_title(f"sensitivity of {o} to {wrt}", fontsize=10)
        fig.tight_layout()
        figs.add(
            fig,
            f"map_{o}",
            f"Sensitivity map of {o}: its value and its exact derivatives (forward-mode AD) over the "
            f"{x} x {y} grid; white line: the no-slip boundary (slip margin = 0) where it crosses the grid.",
        )


def _fig_scatter(figs, df, spec, outputs, params):
    plt = _mpl()
    fig, axs = plt.subplots(len(outputs), len(params), figsize=(3.2 * len(params), 2.6 * len(outputs)), squeeze=False)
    for i, o in enumerate(outputs):
        _, fo, _ = SHOW.get(o, ("", 1.0, o))
        for j, p in enumerate(params):
            _, fp = _param_display(p)
            a = axs[i, j]
            a.plot(df[p] * fp, df[o] * fo, ".", ms=2, alpha=0.5)
            if i == len(outputs) - 1:
                a.set_xlabel(_label(p), fontsize=8)
            if j == 0:
                a.set_ylabel(_out_label(o), fontsize=8)
    fig.tight_layout()
    figs.add(fig, "scatter", "Every output against every swept parameter (one dot per combination).")


def _fig_tornado(figs, base, outputs):
    plt = _mpl()
    outs = [o for o in outputs if o in set(base["output"])]
    if not outs:
        return
    fig, axs = plt.subplots(1, len(outs), figsize=(4.2 * len(outs), 0.35 * base["parameter"].nunique() + 1.6))
    axs = np.atleast_1d(axs)
    for a, o in zip(axs, outs):
        b = base[base["output"] == o].copy()
        b["abs"] = b["elasticity"].abs()
        b = b.dropna(subset=["elasticity"]).sort_values("abs")
        a.barh(b["parameter"], b["elasticity"], color=np.where(b["elasticity"] > 0, "tab:red", "tab:blue"))
        a.axvline(0, color="k", lw=0.6)
        a.set_title(f"{o}: elasticities at the base", fontsize=9)
        a.tick_params(axis="y", labelsize=7)
        a.set_xlabel("d ln(output) / d ln(parameter)")
    fig.tight_layout()
    figs.add(
        fig,
        "tornado",
        "Tornado charts: elasticity (per cent change of the output per per cent change of the parameter) of each "
        "output w.r.t. every continuous parameter at the spec's base point; longest bar = strongest driver.",
    )


def _fig_sobol(figs, sob, method):
    plt = _mpl()
    outs = list(dict.fromkeys(sob["output"]))
    fig, axs = plt.subplots(1, len(outs), figsize=(3.8 * len(outs), 3.4), squeeze=False)
    for a, o in zip(axs[0], outs):
        s = sob[sob["output"] == o]
        x = np.arange(len(s))
        if method == "sobol":
            a.bar(x - 0.2, s["S1"], 0.4, yerr=s["S1_conf"], capsize=3, label="first order S1")
            a.bar(x + 0.2, s["ST"], 0.4, yerr=s["ST_conf"], capsize=3, label="total ST")
            a.set_ylim(0, max(1.05, float(np.nanmax(s["ST"] + s["ST_conf"])) * 1.05))
        else:
            a.bar(x, s["mu_star"], 0.6, yerr=s["mu_star_conf"], capsize=3, label="mu*")
        a.set_xticks(x, [p.split(".")[-1] for p in s["parameter"]], rotation=30, fontsize=8)
        a.set_title(o, fontsize=9)
        a.legend(fontsize=7)
    fig.tight_layout()
    figs.add(
        fig,
        method,
        "Global sensitivity over the sweep's ranges: Sobol first-order (alone) and total (with interactions) "
        "indices with 95% bootstrap intervals (SALib)."
        if method == "sobol"
        else "Morris screening: mean absolute elementary effect mu* with its 95% interval (SALib).",
    )


def _fig_paths(figs, paths):
    plt = _mpl()
    fig, a = plt.subplots(figsize=(7, 6))
    for s, g in paths.groupby("sample"):
        (line,) = a.plot(g["x_mm"], g["y_mm"], lw=1.5, label=f"sample {s}")
        R = float(g["R_mm"].iloc[0])
        if np.isfinite(R):
            phi = np.linspace(0, np.pi, 200)
            a.plot(-R + R * np.cos(phi), R * np.sin(phi), ls="--", lw=0.8, color=line.get_color())
    a.set_aspect("equal")
    a.invert_yaxis()
    a.set_xlabel("x [mm] (initial axle direction)")
    a.set_ylabel("y [mm] (down the slope)")
    a.legend(fontsize=8)
    a.set_title("Small wheel's path on the surface (dashed: eq. (7) circle)")
    figs.add(fig, "paths", "The path on the surface for a few chosen combinations (extremes of t_quarter, R_max).")


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #444}h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #bbb}
table{border-collapse:collapse;font-size:0.85em;margin:0.6em 0}td,th{border:1px solid #ccc;padding:2px 6px;
text-align:right}th{background:#eee}figure{margin:1em 0}figcaption{font-size:0.9em;color:#444}
img{max-width:100%}.note{color:#555;font-size:0.9em}.key{background:#f4f7ff;border-left:4px solid #36c;
padding:0.5em 1em}
"""


def _findings(df, base, sob, method, outputs) -> list[str]:
    """Plain-language statements, each computed from the results files."""
    out = []
    if base is not None and len(base):
        for o in outputs:
            b = base[base["output"] == o].dropna(subset=["elasticity"])
            if len(b):
                top = b.reindex(b["elasticity"].abs().sort_values(ascending=False).index).head(2)
                parts = [f"{r.parameter} ({r.elasticity:+.2f})" for r in top.itertuples()]
                out.append(f"At the base point, {o} is driven most by " + " and ".join(parts) + " (elasticities).")
    if sob is not None and len(sob) and method == "sobol":
        for o in dict.fromkeys(sob["output"]):
            s = sob[sob["output"] == o].sort_values("ST", ascending=False)
            r = s.iloc[0]
            out.append(
                f"Over the sweep's ranges, {r.parameter} explains {r.S1 * 100:.0f}% of the variance of {o} alone "
                f"({r.ST * 100:.0f}% with interactions)."
            )
    if "status" in df:
        counts = df["status"].value_counts()
        n = len(df)
        out.append(
            "Status of the combinations: " + ", ".join(f"{k} {v:,d} ({v / n * 100:.1f}%)" for k, v in counts.items())
        )
    return out


def write_report(results: str | Path, out: str | Path | None = None) -> Path:
    """Write the HTML report of a results folder (and its PNG figures beside it). Returns the HTML path."""
    import pandas as pd

    from ._sweep import load_spec

    results = Path(results)
    if not (results / "manifest.json").exists() or not (results / "summary.parquet").exists():
        raise ConfigError("report", str(results), "is not a finished sweep folder (no manifest.json / summary.parquet)")
    out = Path(out) if out else results / "report.html"
    if out.suffix.lower() not in (".html", ".htm"):
        raise ConfigError("--out", str(out), "must end with .html")
    if not out.resolve().parent.is_dir():
        raise ConfigError("--out", str(out), "folder does not exist")
    man = json.loads((results / "manifest.json").read_text())
    df = pd.read_parquet(results / "summary.parquet")
    spec_doc = man.get("spec") or {}
    spec = None
    try:
        spec = load_spec(man["spec_file"]) if man.get("spec_file") else None
    except Exception:
        spec = None
    if spec is None:
        spec = load_spec(spec_doc, base_dir=man.get("spec_dir") or results)
    base = pd.read_csv(results / "base_sensitivity.csv") if (results / "base_sensitivity.csv").exists() else None
    method = None
    sob = None
    for m in ("sobol", "morris"):
        if (results / f"{m}.csv").exists():
            method, sob = m, pd.read_csv(results / f"{m}.csv")
    paths = pd.read_parquet(results / "paths.parquet") if (results / "paths.parquet").exists() else None
    outputs = [o for o in SHOW if o in df and o != "R"] or [o for o in SHOW if o in df]
    figs = _Figures(out.parent, out.stem)
    xs = _numeric_swept(spec, df)
    if spec.method == "grid" and len(xs) == 1:
        _fig_1d(figs, df, spec, outputs, xs[0])
    elif spec.method == "grid" and len(xs) == 2:
        _fig_maps(figs, df, spec, [o for o in ("t_quarter", "R_max", "slip_margin") if o in df] or outputs, *xs)
    elif xs:
        _fig_scatter(figs, df, spec, outputs[:4], xs[:6])
    if base is not None and len(base):
        _fig_tornado(figs, base, [o for o in ("t_quarter", "R_max", "slip_margin") if o in set(base["output"])])
    if sob is not None and len(sob):
        _fig_sobol(figs, sob, method)
    if paths is not None and len(paths):
        _fig_paths(figs, paths)
    comparison_html = ""
    if spec.reference is not None:
        try:
            from ._compare import compare

            comp = compare([results], models=[spec.model], fit=False)
            parts = []
            for t in comp.tables.values():
                from ._compare import _display

                parts.append(f"<h3>{html.escape(t.name)}</h3>" + _display(t).to_html(escape=True))
                parts.append(t.verdicts.to_html(escape=True))
                parts += [f"<p class='note'>{html.escape(c)}</p>" for c in (t.checks + t.findings)]
            comparison_html = "".join(parts)
        except Exception as e:  # the comparison is a section, not the report: say why it is missing
            comparison_html = f"<p class='note'>Paper comparison unavailable: {html.escape(str(e))}</p>"
    _atomic_bytes(out, _html(man, spec, df, base, sob, method, figs, comparison_html, outputs, results))
    return out


def _html(man, spec, df, base, sob, method, figs, comparison_html, outputs, results) -> str:
    from ._config import resolved_inputs

    e = html.escape
    n = len(df)
    head = df.head(100)
    shown = [c for c in head.columns if not c.startswith(("grad.", "elasticity."))]
    fmt = {c: (lambda v: f"{v:.6g}") for c in shown if head[c].dtype.kind == "f"}
    inputs = resolved_inputs(spec.base)
    swept = set(spec.swept_paths)
    inp_rows = "".join(
        f"<tr><th style='text-align:left'>{e(k)}</th><td>{'swept' if k in swept else f'{v:.6g}'}</td></tr>"
        for k, v in inputs.items()
        if not k.startswith("twin.") or spec.model == "twin"
    )
    findings = _findings(df, base, sob, method, [o for o in ("t_quarter", "R_max", "slip_margin") if o in df])
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>pdm-sim report: {e(spec.name)}</title><style>{_CSS}</style></head><body>",
        f"<h1>pdm-sim report: {e(spec.name)}</h1>",
        f"<p>{e(str(spec.doc.get('description', '')))}</p>",
        f"<p class='note'>model <b>{e(spec.model)}</b>, method {e(spec.method)}, {n:,d} combinations; "
        f"results folder <code>{e(str(results))}</code>; spec hash {e(str(man.get('spec_hash', ''))[:12])}; "
        f"pdm-sim {e(str(man.get('versions', {}).get('pdm-sim', '')))}</p>",
        "<div class='key'><b>What drives the motion</b><ul>"
        + "".join(f"<li>{e(f)}</li>" for f in findings)
        + "</ul></div>",
        "<h2>The object and the settings</h2><table>" + inp_rows + "</table>",
        "<p class='note'>SI units (m, kg, s, rad). Swept: "
        + e(", ".join(f"{p.path}" for p in spec.parameters))
        + "</p>",
        "<h2>Figures</h2>",
    ]
    for fname, caption, b64 in figs.items:
        parts.append(
            f"<figure><img alt='{e(caption)}' src='data:image/png;base64,{b64}'>"
            f"<figcaption>{e(caption)} (<code>{e(fname)}</code>)</figcaption></figure>"
        )
    if comparison_html:
        parts.append("<h2>Comparison with the paper</h2>" + comparison_html)
    if sob is not None:
        parts.append(
            f"<h2>Global indices ({e(method)})</h2>" + sob.to_html(index=False, float_format=lambda v: f"{v:.4f}")
        )
    if base is not None:
        parts.append(
            "<h2>Local sensitivity at the base point</h2>"
            + base.to_html(index=False, float_format=lambda v: f"{v:.6g}")
        )
    parts.append(
        f"<h2>Summary table</h2><p class='note'>First {len(head):,d} of {n:,d} rows (all of them, with the "
        f"derivative columns, in <code>summary.csv</code> / <code>summary.parquet</code>).</p>"
        + head[shown].to_html(index=False, formatters=fmt, na_rep="")
    )
    parts.append("</body></html>")
    return "\n".join(parts)


# --------------------------------------------------------------------------------------------------------- CLI
def register_cli(sub):
    p = sub.add_parser("sensitivity", help="a sweep plus its local (AD) and global (Sobol/Morris) sensitivity")
    p.add_argument("spec", help="sweep spec YAML (its sensitivity: block says what to compute)")
    p.add_argument("--out", help="results folder (default results/<name>)")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--scheduler", help="Dask scheduler address or local:N")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_sensitivity)
    r = sub.add_parser("report", help="an HTML report (figures embedded) of a results folder")
    r.add_argument("results", help="results folder of pdm-sim sweep / sensitivity")
    r.add_argument("--out", help="HTML file (default RESULTS/report.html); PNG figures are written beside it")
    r.set_defaults(func=cmd_report)


def cmd_sensitivity(args) -> int:
    from ._cli import setup_jax

    setup_jax()
    out = run_sensitivity(
        args.spec, args.out, args.overrides, resume=args.resume, scheduler=args.scheduler, progress=not args.no_progress
    )
    print(f"results in {out}; report: pdm-sim report {out}")
    return 0


def cmd_report(args) -> int:
    from ._cli import setup_jax

    setup_jax()
    path = write_report(args.results, args.out)
    print(f"wrote {path}")
    return 0

"""The HTML report of a results folder (``pdm-sim report DIR``): :func:`render` returns the page and its figures,
:func:`write_report` writes them.

The report reads only the folder (:func:`pdm.io.store.read_folder`: the summary, the sensitivity products, the
spec as run and the reference table copied there); no number is retyped or recomputed, except the spec, which is
rebuilt from the manifest. What it shows, for a person who thinks in mm, degrees and seconds:

* the object and the settings the model uses (another model's settings section is left out), in the paper's
  units with a unit column;
* plain-language findings, each computed from the files -- among them how many rows slip, and how many rows'
  window (``simulation.duration``) ends before the object has turned far enough for R_max/d_max to saturate
  (``window_limited``: those rows are dotted on the R_max/d_max maps and left out of their statements); the
  strongest drivers stated as the output's actual change between the end points of each parameter's range, never
  as derivative x range (a linear extrapolation of a non-linear output);
* 1-D curves (a 1-D grid) with the paper's ADAMS values where the sweep is a paper table, or 2-D maps of each
  output and its derivatives (a 2-D grid), every overlay on the cell edges: slipping cells hatched whole, the
  no-slip boundary along the edges between cells that roll and cells that slip, invalid cells grey, derivatives
  of window outputs also masked next to window-limited cells and wherever the window ends inside the half turn;
  each panel's colour scale chosen by the data (:func:`colour_scale`: sequential for one sign, diverging for
  two, log / symmetric-log only across decades; a uniform panel prints its value);
* tornado charts of the end-point changes over comparable ranges (+/- 10 % of every base; a stated typical range
  where the base is 0), each bar labelled with its range; Sobol/Morris indices in rows of three, withheld for an
  output with more than :data:`~pdm.analysis.sensitivity.MAX_IMPUTED_FRACTION` of its design points imputed and
  shown with the fraction otherwise; a few paths labelled with their parameters, every listed path visible;
* every figure :data:`PAGE_PX` wide; tables with a unit column, derivative units that read unambiguously
  (:func:`ratio_unit`), plain numbers with separators (:func:`fmt`), and a summary sample that represents the
  sweep (:func:`summary_sample`) with its flags first, within a 1,280 px screen.

The page is assembled here (:func:`render`: which figures a sweep gets, the paper comparison, the sections in
order); what it shows is made in modules named for it: :mod:`~pdm.report.page` (the skeleton: style, head,
embedded figures, a table), :mod:`~pdm.report.formatting` (numbers, units, labels), :mod:`~pdm.report.maps` (the
2-D maps and their overlays), :mod:`~pdm.report.charts` (1-D curves, scatter, tornado, indices, paths),
:mod:`~pdm.report.findings` (the statements), :mod:`~pdm.report.tables` (settings, base point, indices,
summary); the generic figures are in :mod:`pdm.report.figures`. The names other code imported from this module
before the split stay importable here.
"""

from __future__ import annotations

import html
from pathlib import Path

from ..analysis.compare import compare_table
from ..core.errors import ConfigError
from ..io.files import atomic_write
from ..io.outputs import check_file_target
from ..io.specs import respec_from_manifest, spec_from_manifest
from ..io.store import read_folder
from ..io.tables import read_reference
from ..io.tolerance import is_tolerance_folder
from . import charts, findings, formatting, maps, page, products, tables
from .charts import fig_1d, fig_paths, fig_reference, fig_scatter, fig_sobol, fig_tornado
from .compare import display_table
from .findings import findings as sweep_findings
from .formatting import SHOW, fmt, ratio_unit
from .maps import colour_scale, derivative_mask, fig_maps
from .page import GENERATOR, PAGE_PX, Figures, figures_html, page_head
from .paths import paths_in_display_units
from .tables import SUMMARY_ROWS, base_table, settings_table, sobol_table, summary_sample, summary_table

__all__ = [
    "GENERATOR",
    "PAGE_PX",
    "SHOW",
    "colour_scale",
    "derivative_mask",
    "fmt",
    "ratio_unit",
    "render",
    "summary_sample",
    "write_report",
]

MAP_OUTPUTS = ("t_quarter", "R_max", "slip_margin")  # a 2-D grid's maps, the tornado panels and the findings
MAIN_OUTPUTS = ("t_quarter", "R_max", "d_max", "slip_margin")  # the curves of a 1-D grid, the scatter plots


# ------------------------------------------------------------------------------------------------ render
def render(results: str | Path, stem: str = "report"):
    """The report of a finished results folder: (HTML text, [(png file name, caption, PNG bytes), ...])."""
    results = Path(results)
    try:
        folder = read_folder(results)
    except ConfigError as e:
        raise ConfigError("report", str(results), f"is not a finished sweep folder ({e.rule})") from None
    man, df = folder.manifest, folder.summary
    if is_tolerance_folder(man):  # pdm-sim tolerance: its own page (pdm.report.tolerance)
        from .tolerance import render_tolerance

        return render_tolerance(results, folder, stem)
    spec = spec_from_manifest(man, results)
    base = folder.base_sensitivity
    ref = read_reference(folder.reference_file) if folder.reference_file is not None else None  # SI, plain names
    method, sob = folder.indices
    paths = folder.paths
    outputs = [o for o in SHOW if o in df and o not in ("R", "d_max_half_turn")]
    figs = Figures(stem)
    xs = [p.path for p in spec.parameters if p.path in df and p.path != "object.material"]
    main_outputs = [o for o in MAIN_OUTPUTS if o in df] or outputs
    _sweep_figures(figs, spec, df, ref, xs, main_outputs, outputs)
    comparison_html, labels = "", None
    if ref is not None:
        comparison_html, labels = _comparison(spec, ref, man, df, results)
        if not xs and labels is not None and main_outputs:
            fig_reference(figs, df, ref, main_outputs, labels)
    if base is not None and len(base):
        fig_tornado(figs, base, [o for o in MAP_OUTPUTS if o in set(base["output"])])
    if sob is not None and len(sob):
        fig_sobol(figs, sob, method)
    if paths is not None and len(paths):
        fig_paths(figs, paths_in_display_units(paths))
    text = _html(man, spec, df, base, sob, method, figs, comparison_html, folder, results)
    return text, figs.items


def _sweep_figures(figs, spec, df, ref, xs, main_outputs, outputs) -> None:
    """The figures of the swept parameters ``xs``: curves of a 1-D grid, maps of a 2-D grid, scatter plots of
    anything else (nothing where the sweep has only boolean outputs: the summary table shows them)."""
    if not main_outputs:
        return
    if spec.method == "grid" and len(xs) == 1:
        fig_1d(figs, df, main_outputs, xs[0], ref)
    elif spec.method == "grid" and len(xs) == 2:
        fig_maps(figs, df, [o for o in MAP_OUTPUTS if o in df] or outputs, *xs)
    elif xs:
        fig_scatter(figs, df, main_outputs[:3], xs[:6])


def _comparison(spec, ref, man, df, results) -> tuple[str, list | None]:
    """(the paper-comparison section's HTML, the reference's row labels or None) of a folder with a reference
    table; a comparison that fails says why in the section instead of failing the report."""
    try:
        t = compare_table(spec, ref, respec_from_manifest(man, results), [(man, df)], [], False, 0.02, 0.005)
        labels = list(t.rows)
        parts = [display_table(t).to_html(escape=True, na_rep=""), t.verdicts.to_html(escape=True)]
        parts += [f"<p class='note'>{html.escape(c.text)}</p>" for c in (t.checks + t.findings)]
        return "".join(parts), labels
    except Exception as e:  # the comparison is a section, not the report: say why it is missing
        return f"<p class='note'>Paper comparison unavailable: {html.escape(str(e))}</p>", None


# ------------------------------------------------------------------------------------------------ the page
def _html(man, spec, df, base, sob, method, figs, comparison_html, folder, results) -> str:
    """The page: head and provenance, the findings, the settings, the figures, then the tables."""
    e = html.escape
    n = len(df)
    found = sweep_findings(df, base, sob, method, [o for o in MAP_OUTPUTS if o in df])
    parts = [
        *page_head(f"pdm-sim report: {spec.name}"),
        f"<p>{e(str(spec.doc.get('description', '')))}</p>",
        f"<p class='note'>model <b>{e(spec.model)}</b>, method {e(spec.method)}, {n:,d} combinations; "
        f"results folder <code>{e(str(results))}</code>; spec hash {e(str(man.get('spec_hash', ''))[:12])}; "
        f"pdm-sim {e(str(man.get('versions', {}).get('pdm-sim', '')))}</p>",
    ]
    if not folder.sensitivity_complete:
        parts.append(
            "<div class='warn'>The sensitivity stage of this folder did not finish: derivative-based "
            "figures may be missing (run <code>pdm-sim sensitivity SPEC --resume</code>).</div>"
        )
    parts += [
        "<div class='key'><b>What drives the motion</b><ul>"
        + "".join(f"<li>{e(f)}</li>" for f in found)
        + "</ul></div>",
        "<h2>The object and the settings</h2>" + settings_table(spec),
        "<h2>Figures</h2>",
        *figures_html(figs.items),
    ]
    if comparison_html:
        parts.append("<h2>Comparison with the paper</h2>" + comparison_html)
    if sob is not None:
        parts.append(f"<h2>Global indices ({e(method)})</h2>" + sobol_table(sob, method))
    if base is not None and len(base):
        parts.append(_base_section(base))
    parts.append(_summary_section(df, spec))
    parts.append("</body></html>")
    return "\n".join(parts)


def _base_section(base) -> str:
    return (
        "<h2>Local sensitivity at the base point</h2><p class='note'>Derivatives in the paper's units; "
        "the elasticity is blank where the base value is 0. The output at each end of the comparable range "
        "(+/- 10 % of the base, or the stated typical range where the base is 0) is evaluated, not "
        "extrapolated: the change is their difference, beside the derivative's linear estimate.</p>" + base_table(base)
    )


def _summary_section(df, spec) -> str:
    n = len(df)
    return (
        f"<h2>Summary table</h2><p class='note'>{min(n, SUMMARY_ROWS):,d} of {n:,d} rows"
        + (
            ", a representative sample: every status and window class in proportion to its size, spread over the "
            "sample order"
            if n > SUMMARY_ROWS
            else ""
        )
        + ", flags first, in the paper's units (all of them, SI, with the derivative columns, in "
        "<code>summary.csv</code> / <code>summary.parquet</code>).</p>" + summary_table(df, spec)
    )


def write_report(results: str | Path, out: str | Path | None = None, overwrite: bool = False) -> Path:
    """Write the HTML report of a results folder and its PNG figures beside it; returns the HTML path. An
    existing file of the same name that pdm-sim did not write is refused unless ``overwrite``."""
    results = Path(results)
    out = Path(out) if out else results / "report.html"
    if out.suffix.lower() not in (".html", ".htm"):
        raise ConfigError("--out", str(out), "must end with .html")
    if not out.resolve().parent.is_dir():
        raise ConfigError("--out", str(out), "folder does not exist")
    text, figures = render(results, out.stem)
    targets = [out, *(out.parent / f for f, _, _ in figures)]
    for t in targets:
        check_file_target(t, overwrite)
    for fname, _, data in figures:
        atomic_write(out.parent / fname, data, fsync=False)
    atomic_write(out, text)
    return out


# ------------------------------------------------------------------------------------------------ old names
# What other modules and the tests imported from this module before it was split (issue 20), under the same names.
_CSS, _Figures, _grid, _table = page.CSS, Figures, page.grid, page.table
_pdisp, _odisp = formatting.param_display, formatting.output_display
_label, _out_label = formatting.param_label, formatting.output_label
_edges, _cells, _cell_boundary, _panel, _fig_maps = maps.edges, maps.cells, maps.cell_boundary, maps._panel, fig_maps
ColourScale, UNIFORM_RTOL, LOG_DECADES, ZERO_CHANGE = (
    maps.ColourScale,
    maps.UNIFORM_RTOL,
    maps.LOG_DECADES,
    maps.ZERO_CHANGE,
)
_fig_1d, _fig_reference, _fig_scatter, _fig_tornado = fig_1d, fig_reference, fig_scatter, fig_tornado
_fig_sobol, _fig_paths, VISIBLE_FRACTION = fig_sobol, fig_paths, charts.VISIBLE_FRACTION
_note, _range_text, _has_ends = products.note, products.range_text, products.has_ends
_imputed, _sobol_reported = products.imputed, products.sobol_reported
_findings, _effect_findings = findings.findings, findings.effect_findings
_settings_table, _base_table, _sobol_table, _summary_table = settings_table, base_table, sobol_table, summary_table
SUMMARY_FLAGS, SUMMARY_DIGITS = tables.SUMMARY_FLAGS, tables.SUMMARY_DIGITS

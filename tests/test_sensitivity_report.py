"""Local and global sensitivity, and the HTML report a person opens."""

import base64
import io
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import CONFIGS

import pdm
from pdm.analysis import sensitivity as _sensitivity
from pdm.cli import main
from pdm.report import html as _html

ROOT = Path(__file__).resolve().parents[1]


def test_sobol_indices_of_ishigami_match_analytic_values():
    """Ishigami (a = 7, b = 0.1) on [-pi, pi]^3 has known indices: S1 = (0.3139, 0.4424, 0),
    ST = (0.5576, 0.4424, 0.2437). Our wrapper must reproduce them within SALib's 95% bootstrap intervals."""
    from SALib.test_functions import Ishigami

    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}
    rows = _sensitivity.sobol_indices(lambda X: {"y": Ishigami.evaluate(X)}, problem, 8192, seed=3)
    s1 = np.array([r["S1"] for r in rows])
    st = np.array([r["ST"] for r in rows])
    s1c = np.array([r["S1_conf"] for r in rows])
    stc = np.array([r["ST_conf"] for r in rows])
    exact_s1 = np.array([0.3139, 0.4424, 0.0])
    exact_st = np.array([0.5576, 0.4424, 0.2437])
    assert np.all(np.abs(s1 - exact_s1) <= s1c), (s1, s1c)
    assert np.all(np.abs(st - exact_st) <= stc), (st, stc)


def test_morris_ranks_ishigami_inputs():
    from SALib.test_functions import Ishigami

    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}
    rows = _sensitivity.morris_indices(lambda X: Ishigami.evaluate(X), problem, 200, seed=1)
    mu = {r["parameter"]: r["mu_star"] for r in rows}
    assert mu["x1"] > mu["x3"] > 0 and mu["x2"] > mu["x3"]


@pytest.mark.slow
def test_local_sensitivity_matches_central_fd(basic):
    slopes = np.radians([1.0, 2.7, 4.0])
    radii = np.array([0.026, 0.030, 0.033])
    b, axes = pdm.batch(basic, {"platform.slope": slopes, "object.r_small": radii})
    wrt = ["platform.slope", "object.r_small", "object.axle_length"]
    cols = _sensitivity.local_sensitivity(b, axes, "rolling", ("t_quarter", "R_max", "slip_margin"), wrt)
    # the central differences' 21 rows (3 base rows, each parameter +/- h) as one batch: one compiled evaluate
    cases = []
    for i in range(3):
        row = {"platform.slope": slopes[i], "object.r_small": radii[i], "object.axle_length": basic.object.axle_length}
        cases.append(row)
        for w in wrt:
            h = 1e-6 * float(row[w])
            cases += [{**row, w: row[w] + h}, {**row, w: row[w] - h}]
    fb, fax = pdm.batch(basic, {k: np.array([float(c[k]) for c in cases]) for k in wrt})
    m = pdm.evaluate(fb, fax, "rolling")
    at = lambda j, o: float(np.asarray(getattr(m, o))[j])  # noqa: E731
    for i in range(3):
        base = 7 * i
        for k, w in enumerate(wrt):
            x = float(cases[base][w])
            h = 1e-6 * x
            for o in ("t_quarter", "R_max", "slip_margin"):
                fd = (at(base + 1 + 2 * k, o) - at(base + 2 + 2 * k, o)) / (2 * h)
                assert cols[f"grad.{o}.{w}"][i] == pytest.approx(fd, rel=1e-5, abs=1e-9)
                el = cols[f"elasticity.{o}.{w}"][i]
                assert el == pytest.approx(fd * x / at(base, o), rel=1e-5, abs=1e-9)


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.links, self.tables, self.rows = [], [], 0, 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs.append(a.get("src", ""))
        if tag in ("script", "link") or "href" in a:
            self.links.append((tag, a))
        if tag == "table":
            self.tables += 1


def _spec(tmp_path, **doc):
    d = {
        "name": "t",
        "base": str(CONFIGS / "paper_basic.yaml"),
        "model": "rolling",
        "method": "grid",
        "outputs": ["R", "R_max", "d_max", "t_quarter", "a0", "mu_required_max", "slip_margin", "slips"],
    }
    d.update(doc)
    f = tmp_path / f"{d['name']}.yaml"
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    return f


def _check_html(html_path: Path, n_rows: int):
    text = html_path.read_text()
    p = _Collect()
    p.feed(text)
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    assert p.imgs and all(src.startswith("data:image/png;base64,") for src in p.imgs)
    from PIL import Image

    for src in p.imgs:
        img = Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1])))
        img.verify()
    assert not p.links, p.links  # nothing is fetched: no scripts, stylesheets or links
    summary = text.split("<h2>Summary table</h2>", 1)[1]
    assert len(re.findall(r"<tr>", summary)) == min(n_rows, 100)  # body rows (the header row has a style)
    return text


@pytest.mark.slow
def test_report_of_a_1d_sweep(tmp_path, capsys):
    spec = _spec(
        tmp_path,
        name="slopes",
        parameters={"platform.slope": {"min": "1 deg", "max": "4 deg", "num": 6}},
        sensitivity={"local": True, "global": "morris", "n_trajectories": 8},
    )
    out = tmp_path / "res"
    assert main(["sensitivity", str(spec), "--out", str(out), "--no-progress"]) == 0
    import pandas as pd

    df = pd.read_parquet(out / "summary.parquet")
    assert "grad.t_quarter.platform.slope" in df and "elasticity.t_quarter.platform.slope" in df
    assert (out / "base_sensitivity.csv").exists() and (out / "morris.csv").exists()
    assert main(["report", str(out)]) == 0
    text = _check_html(out / "report.html", len(df))
    assert "1d_platform_slope" in text and (out / "report_1d_platform_slope.png").exists()
    # numbers in the report come from the files: the first t_quarter of the summary appears in the table (to the
    # summary table's significant figures, which let its 16 columns fit the page)
    assert _html.fmt(df["t_quarter"].iloc[0], _html.SUMMARY_DIGITS) in text
    _screenshot_is_not_blank(out / "report.html", tmp_path)


def _screenshot_is_not_blank(html: Path, tmp_path: Path):
    """Debian's chromium, headless, draws the report (tests/test_report_browser.py reads it through playwright)."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("no chromium")
    png = tmp_path / "shot.png"
    subprocess.run(
        [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run",
         f"--user-data-dir={tmp_path / 'prof'}", f"--screenshot={png}", "--window-size=1200,1600", html.as_uri()],
        check=True, capture_output=True, timeout=120,
    )  # fmt: skip
    from PIL import Image

    img = Image.open(png).convert("L")
    assert img.size == (1200, 1600)
    assert np.asarray(img).std() > 10  # not a blank page


@pytest.mark.slow
def test_report_of_a_2d_grid_has_maps_and_boundary(tmp_path):
    spec = _spec(
        tmp_path,
        name="grid2",
        parameters={
            "platform.slope": {"min": "1 deg", "max": "9 deg", "num": 5},
            "object.r_small": {"min": "26 mm", "max": "33 mm", "num": 4},
            "contact.mu_static": {"value": 0.2},
            "contact.mu_dynamic": {"value": 0.2},  # kinetic <= static (a validity rule)
        },
        sensitivity={"local": True},
    )
    out = tmp_path / "res2"
    assert main(["sensitivity", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert main(["report", str(out), "--out", str(tmp_path / "r.html")]) == 0
    text = _check_html(tmp_path / "r.html", 20)
    for o in ("t_quarter", "R_max", "slip_margin"):
        assert (tmp_path / f"r_map_{o}.png").exists()
    assert "no-slip boundary" in text and "tornado" in text
    from PIL import Image

    widths = {f.name: Image.open(f).size[0] for f in tmp_path.glob("r_*.png")}
    assert widths and set(widths.values()) == {_html.PAGE_PX}, widths  # every figure as wide as the page
    settings = text.split("<h2>The object and the settings</h2>", 1)[1].split("<h2>", 1)[0]
    assert "penalty." not in settings and "twin." not in settings  # a rolling report lists the rolling settings
    assert "contact.rolling_resistance" in settings
    summary = text.split("<h2>Summary table</h2>", 1)[1]
    first = re.findall(r"<th>(.*?)</th>", summary)[:4]
    assert first == ["status", "reason", "slips", "sample"], first  # the flags first (no window_limited output)
    import xarray as xr

    from pdm.io.store import _netcdf_engine

    with xr.open_dataset(out / "grid.nc", engine=_netcdf_engine()) as ds:
        assert ds["grad.t_quarter.platform.slope"].shape == (5, 4)


def test_report_bad_folder_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "is not a finished sweep folder" in capsys.readouterr().err


# ------------------------------------------------------------------------------------ issue 22: honest numbers
def test_fmt_plain_numbers_with_separators():
    assert _html.fmt(1559.7) == "1,560"
    assert _html.fmt(1559.7, 3) == "1,560"
    assert _html.fmt(1234567.0, 4) == "1,235,000"
    assert _html.fmt(3.3371, 4) == "3.337"
    assert _html.fmt(0.012345, 3) == "0.0123"
    assert _html.fmt(3.5, 6) == "3.5"  # trailing zeros dropped, as %g does
    assert _html.fmt(-0.0407, 3) == "-0.0407"
    assert _html.fmt(2e-5, 3) == "2e-05" and _html.fmt(3e9, 3) == "3e+09"
    assert _html.fmt(float("nan")) == "" and _html.fmt(float("inf")) == "inf"
    assert _html.fmt(99.96, 3) == "100"  # the rounding carries into the next decade


def test_derivative_units_read_unambiguously():
    assert _html.ratio_unit("mm", "kg/m^3") == "mm/(kg/m^3)"
    assert _html.ratio_unit("s", "") == "s"  # s per dimensionless is s
    assert _html.ratio_unit("", "") == ""  # dimensionless per dimensionless
    assert _html.ratio_unit("", "deg") == "1/deg"
    assert _html.ratio_unit("mm/s", "mm") == "(mm/s)/mm"
    assert _html.ratio_unit("mm", "deg") == "mm/deg"


def test_colour_scale_follows_the_sign_and_spread_of_the_data():
    one_sign = _html.colour_scale(np.linspace(-0.0426, -0.0405, 50), "RdBu_r")
    assert one_sign.kind == "linear" and one_sign.cmap == "Blues_r"
    assert one_sign.norm.vmin == pytest.approx(-0.0426) and one_sign.norm.vmax == pytest.approx(-0.0405)
    uniform = _html.colour_scale(np.full((4, 4), -0.041) + 1e-7 * np.arange(16).reshape(4, 4))
    assert uniform.kind == "uniform" and uniform.value == pytest.approx(-0.041, rel=1e-4)
    assert _html.colour_scale(np.logspace(-3, 2, 40)).kind == "log"
    both = _html.colour_scale(np.linspace(-1.0, 2.0, 30), "RdBu_r")
    assert both.kind == "linear" and both.cmap == "RdBu_r" and both.norm.vcenter == 0.0
    wide = _html.colour_scale(np.concatenate([-np.logspace(-4, 0, 20), np.logspace(-4, 3, 20)]), "RdBu_r")
    assert wide.kind == "symlog" and 0.0 in wide.ticks
    # ticks at 0 and at decades only, at least one decade apart on the colour bar: labels cannot overlap
    pos = np.sort(wide.norm(np.asarray(wide.ticks)))
    assert np.min(np.diff(pos)) >= 0.9 / (np.log10(1e3 / 1e-4) * 2 + 2) - 1e-9
    assert all(t == 0 or np.log10(abs(t)).is_integer() for t in wide.ticks)


def test_slip_cells_hatched_whole_and_boundary_on_their_edges():
    # a 5 x 5 grid whose lower-right corner slips: every slipping cell gets one whole-cell polygon and the
    # boundary runs only along edges between a slipping and a rolling cell
    xe, ye = _html._edges(np.linspace(150, 300, 5)), _html._edges(np.linspace(0.08, 0.16, 5))
    assert xe[0] == pytest.approx(131.25) and xe[-1] == pytest.approx(318.75)  # half a cell beyond the centres
    slips = np.zeros((5, 5), bool)
    slips[:2, 2:] = True  # rows (mu) 0-1, columns (L0) 2-4
    rolls = ~slips
    coll = _html._cells(xe, ye, slips)
    assert len(coll.get_paths()) == int(slips.sum()) == 6
    corners = {tuple(np.round(v, 9)) for p in coll.get_paths() for v in p.vertices}
    assert (round(xe[-1], 9), round(ye[0], 9)) in corners  # the outer half-cells are covered
    segs = _html._cell_boundary(xe, ye, slips, rolls)
    assert len(segs) == 2 + 3  # two vertical edges at x = xe[2], three horizontal at y = ye[2]
    for (x0, y0), (x1, y1) in segs:
        assert (x0 == x1 == xe[2] and y0 in ye[:3]) or (y0 == y1 == ye[2] and x0 in xe[2:])


def test_derivatives_masked_at_and_beside_window_limited_cells():
    limited = np.zeros((6, 6), bool)
    limited[:, 0] = True
    d_half = np.full((6, 6), 28.0)
    d_max = d_half.copy()
    d_max[:, 2] = 27.9  # the window ends inside the half turn (99.6 %, not flagged)
    m = _html.derivative_mask(limited, d_max, d_half)
    assert m[:, :3].all() and not m[:, 3:].any()
    assert _html.derivative_mask(limited)[:, :2].all() and not _html.derivative_mask(limited)[:, 2:].any()


def test_summary_sample_is_representative():
    import pandas as pd

    n = 3600
    status = np.where(np.arange(n) % 60 >= 25, "slips", "ok")
    limited = (np.arange(n) % 60 < 8) | (np.arange(n) < 400)
    df = pd.DataFrame({"sample": np.arange(n), "status": status, "window_limited": limited})
    idx = _html.summary_sample(df, 100)
    assert len(idx) == 100 and np.all(np.diff(idx) > 0)
    pick = df.iloc[idx]
    for key, g in df.groupby(["status", "window_limited"]):
        share = len(g) / n
        got = ((pick["status"] == key[0]) & (pick["window_limited"] == key[1])).sum()
        assert got >= 1 and abs(got - 100 * share) <= 1.5, (key, got, share)
    assert idx.max() > 0.9 * n  # spread over the whole sweep, not its first rows
    assert list(_html.summary_sample(df.head(30), 100)) == list(range(30))


def test_sobol_indices_withheld_above_the_imputed_fraction():
    import pandas as pd

    rows = []
    for o, bad in (("R_max", 3092), ("t_quarter", 0), ("slip_margin", 200)):
        for p in ("platform.slope", "object.r_small"):
            rows.append(
                {"output": o, "parameter": p, "S1": 0.4, "S1_conf": 0.05, "ST": 0.85, "ST_conf": 0.1,
                 "n_replaced": bad, "n_model_runs": 16384, "imputed_fraction": bad / 16384}
            )  # fmt: skip
    sob = pd.DataFrame(rows)
    reported, over = _html._sobol_reported(sob)
    assert set(over) == {"R_max"} and over["R_max"] == pytest.approx(0.1887, abs=1e-4)
    assert set(reported["output"]) == {"t_quarter", "slip_margin"}  # 1.2 % imputed: reported, with the fraction
    df = pd.DataFrame({"status": ["ok"] * 4})
    text = " ".join(_html._findings(df, None, sob, "sobol", ["t_quarter", "R_max", "slip_margin"]))
    assert "not reported for R_max (19 % of 16,384)" in text and "lengthen simulation.duration" in text
    assert "variance of R_max" not in text
    assert "variance of slip_margin alone (85% with interactions; imputed 1.2 % of 16,384 runs)" in text
    table = _html._sobol_table(sob, "sobol")
    assert "3,092 (18.9 %)" in table and "200 (1.2 %)" in table and "not reported" in table


@pytest.mark.slow  # a Jacobian and an end-point batch at the base point: ~30-40 s of CPU with compilation
def test_base_point_effects_are_end_point_changes(basic, tmp_path):
    from pdm.io.specs import load_spec

    spec = load_spec(
        _spec(
            tmp_path,
            name="ends",
            parameters={"platform.slope": {"min": "1 deg", "max": "9 deg", "num": 3}},
        )
    )
    b = _sensitivity.base_point_sensitivity(spec)
    assert not b["parameter"].str.startswith(("penalty.", "twin.", "simulation.")).any()
    t = b[b["output"] == "t_quarter"].set_index("parameter")
    base_slope = float(spec.base.platform.slope)
    s = t.loc["platform.slope"]
    # the comparable range is +/- 10 % of the base for a swept parameter too; its swept range is reported beside
    assert s.range_low == pytest.approx(0.9 * base_slope) and s.range_high == pytest.approx(1.1 * base_slope)
    assert s.range_source == "base +/- 10 %"
    for lo, hi, eff, y_lo, y_hi in (
        (s.range_low, s.range_high, s.range_effect, s.y_low, s.y_high),
        (s.swept_low, s.swept_high, s.swept_effect, s.swept_y_low, s.swept_y_high),
    ):
        m_lo = float(pdm.metrics(pdm.replace(spec.base, {"platform.slope": lo})).t_quarter)
        m_hi = float(pdm.metrics(pdm.replace(spec.base, {"platform.slope": hi})).t_quarter)
        assert y_lo == pytest.approx(m_lo, rel=1e-9) and y_hi == pytest.approx(m_hi, rel=1e-9)
        assert eff == pytest.approx(m_hi - m_lo, rel=1e-9)
    assert np.radians(1.0) == pytest.approx(s.swept_low) and np.radians(9.0) == pytest.approx(s.swept_high)
    # over 1-9 deg the derivative's linear extrapolation overstates the change of this non-linear output
    assert abs(s.grad * (s.swept_high - s.swept_low)) > 1.3 * abs(s.swept_effect)
    assert np.isnan(t.loc["object.r_big", "swept_low"])  # not swept
    crr = t.loc["contact.rolling_resistance"]
    assert (crr.range_low, crr.range_high) == (0.0, 0.005) and crr.range_effect > 0
    # R_max at the basic test: the 6 s window ends just inside the half turn, so the 0.15 mm the slope seems to
    # change it by is the window's (the half-turn value does not depend on the slope); L0's 170 mm is the path's
    r = b[b["output"] == "R_max"].set_index("parameter")
    assert r.loc["platform.slope", "range_note"] == "window ends inside the half turn"
    assert np.isnan(r.loc["platform.slope", "range_effect"])
    assert r.loc["object.axle_length", "range_effect"] == pytest.approx(0.170, abs=0.002)
    assert r.loc["object.axle_length", "range_note"] == ""


@pytest.mark.slow
def test_map_caption_promises_only_what_is_drawn():
    """A 2-D grid without derivative columns gets value maps whose caption mentions no derivatives; with them,
    the caption names each panel's colour scale; slip cells are hatched on a 5 x 5 grid."""
    import pandas as pd

    L, mu = np.meshgrid(np.linspace(0.15, 0.30, 5), np.linspace(0.08, 0.16, 5))
    margin = mu.ravel() - 0.11
    df = pd.DataFrame(
        {
            "object.axle_length": L.ravel(),
            "contact.mu_static": mu.ravel(),
            "t_quarter": 3.0 + L.ravel(),
            "slip_margin": margin,
            "status": np.where(margin < 0, "slips", "ok"),
        }
    )
    figs = _html._Figures("r")
    _html._fig_maps(figs, df, ["t_quarter"], "object.axle_length", "contact.mu_static")
    ((_name, caption, png),) = figs.items
    assert "derivative" not in caption and "its value over" in caption and "no-slip boundary" in caption
    from PIL import Image

    assert Image.open(io.BytesIO(png)).size[0] == _html.PAGE_PX
    df["grad.t_quarter.object.axle_length"] = 1.0 + 0 * margin  # uniform: printed, not a colour bar
    df["grad.t_quarter.contact.mu_static"] = 0.0 * margin
    figs = _html._Figures("r")
    _html._fig_maps(figs, df, ["t_quarter"], "object.axle_length", "contact.mu_static")
    caption = figs.items[0][1]
    assert "exact derivatives" in caption and "axle_length: uniform, mu_static: uniform" in caption


def test_settings_table_lists_the_models_own_settings_and_what_penalty_stiffness_means():
    """Issue 22: a rolling report lists no penalty.* setting; a penalty report shows penalty.stiffness in N as the
    force at 1 mm penetration (the stored quantity), not as a bare N beside an exponent of 2.2."""
    from pdm.io.specs import load_spec
    from pdm.report.html import _settings_table

    def table(model):
        doc = {
            "name": "t",
            "base": "paper_basic.yaml",
            "model": model,
            "method": "grid",
            "parameters": {"platform.slope": {"values": ["2 deg", "3 deg"]}},
        }
        return _settings_table(load_spec(doc, base_dir=str(CONFIGS)))

    rolling, penalty = table("rolling"), table("penalty")
    assert "penalty." not in rolling and "object.r_small" in rolling
    assert "penalty.stiffness" in penalty and "N (the force at 1 mm penetration)" in penalty


def test_paths_shown_in_paper_units():
    """Issue 20: path_table's records are SI (x, y, R in m, heading in rad); the report converts them through
    core.units (mm, deg) for the paths figure, and shows a folder written with mm/deg columns as it is."""
    import pandas as pd

    from pdm.report.paths import paths_in_display_units

    si = pd.DataFrame({"sample": [0, 0], "t": [0.0, 1.0], "x": [0.0, 0.012], "y": [0.0, -0.5],
                       "heading": [0.0, np.pi / 2], "R": [0.852, 0.852], "param.platform.slope": [0.047, 0.047]})  # fmt: skip
    shown = paths_in_display_units(si)
    np.testing.assert_allclose(shown["x_mm"], [0.0, 12.0])
    np.testing.assert_allclose(shown["y_mm"], [0.0, -500.0])
    np.testing.assert_allclose(shown["heading_deg"], [0.0, 90.0])
    np.testing.assert_allclose(shown["R_mm"], [852.0, 852.0])
    assert "x" not in shown and list(shown["param.platform.slope"]) == [0.047, 0.047]  # parameters stay SI
    old = shown.copy()
    assert paths_in_display_units(old) is old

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


def test_local_sensitivity_matches_central_fd(basic):
    slopes = np.radians([1.0, 2.7, 4.0])
    radii = np.array([0.026, 0.030, 0.033])
    b, axes = pdm.batch(basic, {"platform.slope": slopes, "object.r_small": radii})
    wrt = ["platform.slope", "object.r_small", "object.axle_length"]
    cols = _sensitivity.local_sensitivity(b, axes, "rolling", ("t_quarter", "R_max", "slip_margin"), wrt)
    for i in range(3):
        p = pdm.replace(basic, {"platform.slope": slopes[i], "object.r_small": radii[i]})
        for w in wrt:
            x = float(pdm.get(p, w))
            h = 1e-6 * x
            hi = pdm.metrics(pdm.replace(p, {w: x + h}))
            lo = pdm.metrics(pdm.replace(p, {w: x - h}))
            y = pdm.metrics(p)
            for o in ("t_quarter", "R_max", "slip_margin"):
                fd = (float(getattr(hi, o)) - float(getattr(lo, o))) / (2 * h)
                assert cols[f"grad.{o}.{w}"][i] == pytest.approx(fd, rel=1e-5, abs=1e-9)
                el = cols[f"elasticity.{o}.{w}"][i]
                assert el == pytest.approx(fd * x / float(getattr(y, o)), rel=1e-5, abs=1e-9)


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
    # numbers in the report come from the files: the first t_quarter of the summary appears in the table
    assert f"{df['t_quarter'].iloc[0]:.6g}" in text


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
    import xarray as xr

    from pdm.io.store import _netcdf_engine

    with xr.open_dataset(out / "grid.nc", engine=_netcdf_engine()) as ds:
        assert ds["grad.t_quarter.platform.slope"].shape == (5, 4)


def test_report_bad_folder_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "is not a finished sweep folder" in capsys.readouterr().err


@pytest.mark.skipif(not (shutil.which("chromium") or shutil.which("chromium-browser")), reason="no chromium")
def test_report_screenshot_in_headless_chromium(tmp_path):
    spec = _spec(tmp_path, name="shot", parameters={"platform.slope": {"values": ["1 deg", "2 deg", "3 deg"]}})
    out = tmp_path / "res"
    assert main(["sensitivity", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert main(["report", str(out)]) == 0
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    png = tmp_path / "shot.png"
    subprocess.run(
        [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run",
         f"--user-data-dir={tmp_path / 'prof'}", f"--screenshot={png}", "--window-size=1200,1600",
         (out / "report.html").as_uri()],
        check=True, capture_output=True, timeout=120,
    )  # fmt: skip
    from PIL import Image

    img = Image.open(png).convert("L")
    assert img.size == (1200, 1600)
    assert np.asarray(img).std() > 10  # not a blank page

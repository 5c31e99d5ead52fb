"""The main job's report (README command 1) in a real browser: Debian's chromium, driven headless by playwright.

Checks what a reader would notice: every image decodes at its natural size, no element is wider than the page,
the page fetches nothing from the network, and the report says what the issue asked for (the window-limited rows
counted, the slip region hatched on every map, rolling resistance in the ranking). The screenshot is kept in the
test's tmp dir. In CI (``CI`` set) a missing chromium is a failure, never a skip: ``.ci/run`` installs it."""

import os
import shutil

import pandas as pd
import pytest
from conftest import CONFIGS

from pdm.analysis import sensitivity as _sens
from pdm.cli import main
from pdm.report import html as _html

SPEC = CONFIGS.parent / "sweeps" / "sensitivity_map.yaml"


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing in CI (.ci/run installs it with apt-get)")
        pytest.skip("no chromium on this machine (apt-get install chromium)")
    return exe


@pytest.fixture(scope="module")
def main_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("main") / "sensitivity_map"
    assert main(["sensitivity", str(SPEC), "--out", str(out), "--no-progress"]) == 0
    assert main(["report", str(out)]) == 0
    return out


@pytest.mark.slow
def test_main_report_content(main_report):
    df = pd.read_parquet(main_report / "summary.parquet")
    text = (main_report / "report.html").read_text()
    n_limited = int(df["window_limited"].sum())
    assert 0 < n_limited < len(df)  # the 0.5 deg corner does not cover a half turn in 6 s
    assert f"{n_limited:,d} of {len(df):,d} rows do not cover a half turn" in text
    base = pd.read_csv(main_report / "base_sensitivity.csv")
    crr = base[(base["parameter"] == "contact.rolling_resistance") & (base["output"] == "t_quarter")]
    assert len(crr) == 1 and crr["range_effect"].iloc[0] > 0  # ranked although its base value is 0
    assert "rolling_resistance" in text
    for o in ("t_quarter", "R_max", "slip_margin"):
        assert (main_report / f"report_map_{o}.png").is_file()
    assert "Hatched ////: the object slips there" in text
    # issue 22: no headline larger than the quantity -- effects are end-point changes over comparable ranges
    t = base[base["output"] == "t_quarter"].set_index("parameter")
    slope = t.loc["platform.slope"]
    assert slope.range_source == "base +/- 10 %" and slope.range_effect == pytest.approx(slope.y_high - slope.y_low)
    assert abs(slope.range_effect) < slope.y_base  # -0.34 s at 3.34 s (derivative x swept range said -7.1 s)
    assert abs(slope.swept_effect) < max(slope.swept_y_low, slope.swept_y_high)
    assert f"{_html.fmt(slope.y_low, 4)} to {_html.fmt(slope.y_high, 4)} s over 2.43-2.97 deg" in text
    # Sobol indices of the window outputs are withheld (19 % imputed), the others carry their fraction
    sob = pd.read_csv(main_report / "sobol.csv")
    frac = sob.groupby("output")["imputed_fraction"].first()
    assert frac["R_max"] > _sens.MAX_IMPUTED_FRACTION and frac["t_quarter"] == 0
    assert f"not reported for R_max ({frac['R_max'] * 100:.0f} % of 16,384)" in text
    assert "variance of R_max" not in text and "imputed 0.0 % of 16,384 runs" in text
    # the settings table lists what the rolling model uses; every figure is 1200 px wide
    settings = text.split("<h2>The object and the settings</h2>", 1)[1].split("<h2>", 1)[0]
    assert "penalty." not in settings and "twin." not in settings
    from PIL import Image

    assert {Image.open(f).size[0] for f in main_report.glob("report_*.png")} == {1200}


@pytest.mark.slow
def test_main_report_in_headless_chromium(main_report, tmp_path):
    exe = _chromium()
    from playwright.sync_api import sync_playwright

    requests = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        page.on("request", lambda r: requests.append(r.url))
        page.goto((main_report / "report.html").as_uri())
        page.wait_for_load_state("load")
        images = page.evaluate("Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight])")
        page_width = page.evaluate("document.documentElement.clientWidth")
        too_wide = page.evaluate(
            """w => Array.from(document.querySelectorAll('body *')).filter(e => {
                   const r = e.getBoundingClientRect(); return r.right > w + 1 && getComputedStyle(e).overflowX !== 'auto';
               }).filter(e => !e.closest('.scroll')).map(e => e.tagName)""",
            page_width,
        )
        scroll_width = page.evaluate("document.documentElement.scrollWidth")
        shot = tmp_path / "report.png"
        page.screenshot(path=str(shot), full_page=True)
        browser.close()
    assert images and all(done and w > 0 and h > 0 for done, w, h in images), images
    assert scroll_width <= page_width, (scroll_width, page_width)
    assert too_wide == [], too_wide
    external = [u for u in requests if not u.startswith(("file:", "data:"))]
    assert external == [], external
    from PIL import Image

    img = Image.open(shot)
    assert img.size[0] == 1200 and img.size[1] > 2000


@pytest.mark.slow
def test_main_report_fits_1280_px(main_report, tmp_path):
    """At 1,280 px (issue 22) every table fits without scrolling (the summary's flags are on screen) and every
    figure is shown at its natural 1,200 px."""
    exe = _chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto((main_report / "report.html").as_uri())
        page.wait_for_load_state("load")
        boxes = page.evaluate(
            "Array.from(document.querySelectorAll('.scroll')).map(d => [d.scrollWidth, d.clientWidth])"
        )
        images = page.evaluate(
            "Array.from(document.images).map(i => [i.naturalWidth, i.getBoundingClientRect().width])"
        )
        flags = page.evaluate(
            """() => Array.from(document.querySelector('table.summary').rows[0].cells).slice(0, 4)
                   .map(c => [c.textContent, c.getBoundingClientRect().right])"""
        )
        page.screenshot(path=str(tmp_path / "report_1280.png"), full_page=True)
        browser.close()
    assert boxes and all(sw <= cw for sw, cw in boxes), boxes
    assert images and all(w == 1200 and shown == 1200 for w, shown in images), images
    assert [f for f, _ in flags] == ["status", "reason", "window_limited", "slips"]
    assert all(right <= 1280 for _, right in flags)


@pytest.mark.parametrize("ci", ["1", None])
def test_no_chromium_is_decided_when_the_test_runs(ci, monkeypatch, tmp_path):
    """A machine without chromium: a skip on a developer's machine, a failure in CI (decided at run time, from the
    PATH and the CI variable as they are then, not when the module was collected)."""
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no chromium on it
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
        with pytest.raises(pytest.skip.Exception):
            _chromium()
    else:
        monkeypatch.setenv("CI", ci)
        with pytest.raises(pytest.fail.Exception, match="chromium is missing in CI"):
            _chromium()

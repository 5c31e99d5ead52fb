"""Fit uncertainty when the model is not the world (pdm.inverse.stats): HAC against a hand computation (and statsmodels
when installed), bandwidth rule, block bootstrap, residual diagnostics and warning, bound-respecting intervals,
a fixed-seed coverage check, and the example fits' intervals (configs/fit_tracked_basic.yaml contains its stated
truth; the Table 1 c_rr interval stays above 0)."""

import importlib.util
import json
import math

import numpy as np
import pytest
from conftest import CONFIGS

import pdm as _fit
from pdm.cli import main
from pdm.inverse import stats as _fit_stats

HAVE_TWIN = importlib.util.find_spec("mujoco") is not None


def _one_series_layout(T):
    return _fit_stats.Layout([0] * T, range(T), [0] * T, ["a"], [T])


def test_hac_matches_hand_computation():
    """One trajectory, one component, 1 parameter, bandwidth 1: cov = m/(m-n) (sum g^2 + 2 * 1/2 * sum g_t g_{t-1})
    / (sum J^2)^2 with g_t = J_t r_t, worked out by hand."""
    J = np.array([[1.0], [2.0], [1.0], [-1.0], [3.0]])
    r = np.array([0.5, -0.25, 1.0, 2.0, 0.0])
    # g = [0.5, -0.5, 1.0, -2.0, 0.0]; sum g^2 = 0.25 + 0.25 + 1 + 4 + 0 = 5.5
    # sum g_t g_{t-1} = 0.5*-0.5 + -0.5*1 + 1*-2 + -2*0 = -0.25 - 0.5 - 2 = -2.75; weight 1 - 1/2 = 0.5
    # S = 5.5 + 2 * 0.5 * -2.75 = 2.75; sum J^2 = 1 + 4 + 1 + 1 + 9 = 16; m/(m-n) = 5/4
    expected = 5 / 4 * 2.75 / 16**2
    cov, lags = _fit_stats.hac_covariance(J, r, _one_series_layout(5), lags=1)
    assert lags == [1]
    assert cov[0, 0] == pytest.approx(expected, rel=1e-12)
    # bandwidth 0 is White's heteroscedasticity-robust sandwich: 5/4 * 5.5 / 16^2
    cov0, _ = _fit_stats.hac_covariance(J, r, _one_series_layout(5), lags=0)
    assert cov0[0, 0] == pytest.approx(5 / 4 * 5.5 / 256, rel=1e-12)


def test_hac_two_trajectories_are_independent_and_components_share_a_frame():
    """Scores of a frame's components add before the lag sums; two trajectories add their long-run sums."""
    rng = np.random.default_rng(3)
    J = rng.normal(size=(12, 2))
    r = rng.normal(size=12)
    # trajectory 0: 3 frames x (x, y); trajectory 1: 6 frames x (x)
    lay = _fit_stats.Layout([0] * 6 + [1] * 6, [0, 0, 1, 1, 2, 2, *range(6)], [0, 1] * 3 + [0] * 6, ["a", "b"], [3, 6])
    cov, _ = _fit_stats.hac_covariance(J, r, lay, lags=1)
    s = J * r[:, None]
    g0 = s[0:6:2] + s[1:6:2]
    g1 = s[6:]
    # the oracle's long-run sums: statsmodels' Newey-West per panel (Bartlett weights, lag 1), summed over panels
    sc = pytest.importorskip("statsmodels.stats.sandwich_covariance")
    S = sc.S_nw_panel(np.vstack([g0, g1]), sc.weights_bartlett(1), [(0, 3), (3, 9)])
    B = np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(cov, 12 / 10 * B @ S @ B, rtol=1e-10)


def test_hac_matches_statsmodels():
    sm = pytest.importorskip("statsmodels.api")
    from statsmodels.stats.sandwich_covariance import cov_hac

    rng = np.random.default_rng(11)
    T = 80
    X = np.column_stack([np.ones(T), np.linspace(0, 1, T)])
    e = np.zeros(T)
    for t in range(1, T):
        e[t] = 0.7 * e[t - 1] + rng.normal()
    y = X @ [1.0, 2.0] + e
    ols = sm.OLS(y, X).fit()
    ref = cov_hac(ols, nlags=4, use_correction=True)
    cov, _ = _fit_stats.hac_covariance(X, ols.resid, _one_series_layout(T), lags=4)
    np.testing.assert_allclose(cov, ref, rtol=1e-10)


def test_bandwidth_rule_grows_with_correlation():
    rng = np.random.default_rng(0)
    T = 120
    white = rng.normal(size=(T, 2))
    ar = np.zeros((T, 2))
    for t in range(1, T):
        ar[t] = 0.9 * ar[t - 1] + rng.normal(size=2)
    assert _fit_stats.bandwidth(white) <= 3
    assert _fit_stats.bandwidth(ar) >= 8
    assert _fit_stats.bandwidth(white, "newey-west") == math.floor(4 * 1.2 ** (2 / 9))


def test_block_bootstrap_close_to_sandwich_for_independent_residuals():
    rng = np.random.default_rng(5)
    T = 200
    J = np.column_stack([np.ones(T), np.linspace(-1, 1, T)])
    r = rng.normal(size=T)
    r -= J @ np.linalg.lstsq(J, r, rcond=None)[0]  # residuals of a least-squares fit: J^T r = 0
    lay = _one_series_layout(T)
    cov_bs, lengths = _fit_stats.block_bootstrap_covariance(J, r, lay, block_length=1, n_boot=2000, seed=1)
    cov_hc, _ = _fit_stats.hac_covariance(J, r, lay, lags=0)
    assert lengths == [1]
    np.testing.assert_allclose(np.sqrt(np.diag(cov_bs)), np.sqrt(np.diag(cov_hc)), rtol=0.06)


def test_hac_coverage_with_correlated_noise_fixed_seed():
    """A small coverage check: a straight line fitted to AR(1) noise (rho 0.8, 120 points), 400 replications. The
    Gauss-Newton 95% interval of the slope covers about half the time; the HAC interval (Andrews bandwidth) about
    80% -- much better, still short of 95% at this strong a correlation (HAC's known small-sample bias), which is
    why the fit adds the model-form term."""
    rng = np.random.default_rng(12)
    T, n_rep = 120, 400
    X = np.column_stack([np.ones(T), np.linspace(0, 1, T)])
    lay = _one_series_layout(T)
    hit_gn = hit_hac = 0
    for _ in range(n_rep):
        e = np.zeros(T)
        e[0] = rng.normal() / math.sqrt(1 - 0.64)
        for t in range(1, T):
            e[t] = 0.8 * e[t - 1] + rng.normal()
        beta, *_ = np.linalg.lstsq(X, e, rcond=None)  # truth: 0
        r = e - X @ beta
        se_gn = math.sqrt((r @ r) / (T - 2) * np.linalg.inv(X.T @ X)[1, 1])
        cov, _ = _fit_stats.hac_covariance(X, r, lay)
        hit_gn += abs(beta[1]) < 1.98 * se_gn
        hit_hac += abs(beta[1]) < 1.98 * math.sqrt(cov[1, 1])
    assert hit_gn / n_rep < 0.55  # measured 0.46
    assert 0.72 < hit_hac / n_rep < 0.95  # measured 0.785
    assert hit_hac - hit_gn > 0.2 * n_rep


def test_ar1_sum_matches_dense_toeplitz():
    """_ar1_sum (an O(T n^2) recursion) equals X^T K X with the dense K[i, j] = rho^|i-j|."""
    rng = np.random.default_rng(4)
    X = rng.normal(size=(37, 3))
    for rho in (0.0, 0.5, 0.97):
        K = rho ** np.abs(np.subtract.outer(np.arange(37), np.arange(37)))
        np.testing.assert_allclose(_fit_stats._ar1_sum(X, rho), X.T @ K @ X, rtol=1e-12, atol=1e-12)


def test_ar1_covariance_is_gauss_newton_for_white_residuals():
    """Independent residuals (no structure): the AR(1) sandwich is close to s^2 (J^T J)^-1 (REML finds a misfit share
    of ~4%, which widens it by ~15%: conservative, never narrower)."""
    rng = np.random.default_rng(8)
    T = 400
    J = np.column_stack([np.ones(T), np.linspace(-1, 1, T)])
    r = rng.normal(size=T)
    r -= J @ np.linalg.lstsq(J, r, rcond=None)[0]
    cov, rhos = _fit_stats.ar1_covariance(J, r, _one_series_layout(T))
    gn = (r @ r) / (T - 2) * np.linalg.inv(J.T @ J)
    assert rhos == [0.0]  # no structure: no misfit named
    np.testing.assert_allclose(np.sqrt(np.diag(cov)), np.sqrt(np.diag(gn)), rtol=0.25)  # measured +15%


def test_ar1_coverage_with_smooth_misfit_plus_noise_fixed_seed():
    """A line fitted to a smooth AR(1) misfit (rho 0.97) plus white noise, 120 points, 300 replications: HAC and
    Gauss-Newton cover the slope far less than 95%; the AR(1)-plus-noise sandwich covers clearly more (measured
    numbers in the asserts' comments)."""
    rng = np.random.default_rng(21)
    T, n_rep, rho = 120, 300, 0.97
    X = np.column_stack([np.ones(T), np.linspace(0, 1, T)])
    lay = _one_series_layout(T)
    hit = {"gn": 0, "hac": 0, "ar1": 0}
    for _ in range(n_rep):
        d = np.zeros(T)
        d[0] = rng.normal() / math.sqrt(1 - rho**2)
        for t in range(1, T):
            d[t] = rho * d[t - 1] + rng.normal()
        e = 0.3 * d + rng.normal(size=T)  # misfit sd ~1.2 against noise sd 1
        beta, *_ = np.linalg.lstsq(X, e, rcond=None)  # truth: 0
        r = e - X @ beta
        se = {
            "gn": math.sqrt((r @ r) / (T - 2) * np.linalg.inv(X.T @ X)[1, 1]),
            "hac": math.sqrt(_fit_stats.hac_covariance(X, r, lay)[0][1, 1]),
            "ar1": math.sqrt(_fit_stats.ar1_covariance(X, r, lay)[0][1, 1]),
        }
        for k, v in se.items():
            hit[k] += abs(beta[1]) < 1.98 * v
    cov = {k: v / n_rep for k, v in hit.items()}
    assert cov["gn"] < 0.4, cov  # measured 0.28
    assert cov["hac"] < 0.55, cov  # measured 0.44
    # measured 0.59: rho is underestimated from the residuals of a fit that absorbed part of the misfit (a REML
    # fit of the same model, tried, reached 0.84 here but covered less on the twin-made data of
    # benchmarks/records/fit_coverage.md, where the model-form term carries most of the width)
    assert cov["ar1"] > 0.5, cov
    assert cov["ar1"] - cov["hac"] > 0.1, cov


def test_misfit_scale():
    """1 without structure (a misfit below the noise is not measured); for a smooth misfit the square root of its
    visible sum of squares over the twin refit's; never below 1; 1 without the twin refit's residuals."""
    rng = np.random.default_rng(6)
    T = 150
    lay = _one_series_layout(T)
    white = rng.normal(size=T)
    assert _fit_stats.misfit_scale(white, lay, 0.1 * rng.normal(size=T)) == 1.0
    smooth = 3.0 * np.sin(np.linspace(0, 3, T)) + 0.2 * rng.normal(size=T)
    v_m, rho, _, structured = _fit_stats._ar1_plus_noise(smooth)
    assert structured and rho > 0.9
    r_twin = 0.05 * np.sin(np.linspace(0, 3, T))
    k = _fit_stats.misfit_scale(smooth, lay, r_twin)
    assert k == pytest.approx(min(math.sqrt(v_m * T / np.sum(r_twin**2)), _fit_stats.SCALE_MAX))
    assert 10 < k <= _fit_stats.SCALE_MAX
    assert _fit_stats.misfit_scale(smooth, lay, 100 * r_twin) == 1.0  # the twin's misfit is larger: no scaling
    assert _fit_stats.misfit_scale(smooth, lay, None) == 1.0


def test_diagnostics_and_warning():
    rng = np.random.default_rng(2)
    T = 100
    lay = _fit_stats.Layout([0] * 2 * T, np.repeat(np.arange(T), 2), [0, 1] * T, ["run"], [T])
    white = rng.normal(size=2 * T)
    d = _fit_stats.diagnostics(white, lay)
    assert not d["run"].structured and _fit_stats.structure_warning(d) is None
    assert d["run"].frames == T and d["run"].heading is None and list(d["run"].components()) == ["x", "y"]
    for c in ("x", "y"):
        v = getattr(d["run"], c)
        assert abs(v.lag1) < 0.3
        assert v.durbin_watson == pytest.approx(2 * (1 - v.lag1), abs=0.1)
    smooth = white + 3 * np.repeat(np.sin(np.linspace(0, 6, T)), 2)
    d = _fit_stats.diagnostics(smooth, lay)
    assert d["run"].structured and d["run"].x.lag1 > 0.7 and d["run"].x.durbin_watson < 0.6
    w = _fit_stats.structure_warning(d)
    assert w and "run" in w and "model error" in w


def test_bounded_intervals_never_cross_bounds():
    # far from the bounds: the plain Wald interval to first order
    lo, hi = _fit_stats.bounded_interval(0.5, 0.001, 0.0, 1.0, 1.96)
    assert lo == pytest.approx(0.5 - 1.96e-3, rel=1e-5) and hi == pytest.approx(0.5 + 1.96e-3, rel=1e-5)
    # a value one standard error above a lower bound (Table 1's c_rr): stays above it, asymmetric
    lo, hi = _fit_stats.bounded_interval(0.0004, 0.0004, 0.0, 0.05, 1.96)
    assert 0 < lo < 0.0004 < hi and hi - 0.0004 > 0.0004 - lo
    lo, hi = _fit_stats.bounded_interval(0.0004, 0.0004, 0.0, None, 1.96)
    assert lo > 0
    lo, hi = _fit_stats.bounded_interval(-0.0004, 0.01, None, 0.0, 1.96)
    assert hi < 0
    lo, hi = _fit_stats.bounded_interval(0.99, 0.01, 0.0, 1.0, 1.96)
    assert 0.9 < lo < 0.99 < hi < 1
    lo, hi = _fit_stats.bounded_interval(0.999, 0.5, 0.0, 1.0, 1.96)  # se >> room: the whole range, no further
    assert 0 <= lo < 1e-100 and 0.999 < hi <= 1
    assert _fit_stats.bounded_interval(0.0, 0.1, 0.0, 1.0) == (0.0, pytest.approx(0.196))
    assert _fit_stats.bounded_interval(3.0, 0.5, None, None) == (pytest.approx(2.02), pytest.approx(3.98))


def test_intervals_settings_are_checked():
    assert _fit_stats.parse_settings(None)["method"] == "ar1"
    with pytest.raises(ValueError, match="must be one of"):
        _fit_stats.parse_settings({"method": "jackknife"})
    with pytest.raises(ValueError, match="is not an intervals setting"):
        _fit_stats.parse_settings({"metod": "hac"})
    with pytest.raises(ValueError, match=">= 1"):
        _fit_stats.parse_settings({"contact_factor": 0.5})


def test_table1_crr_interval_stays_above_zero():
    res = _fit.fit_spec(CONFIGS / "fit_paper_table1.yaml")
    lo, hi = res.ci95["contact.rolling_resistance"]
    assert 0 < lo < res.values["contact.rolling_resistance"] < hi <= 0.05
    assert "never cross a bound" in res.uncertainty.description
    assert res.uncertainty.model_form is None  # a summary table: no model-form term


@pytest.mark.skipif(not HAVE_TWIN, reason="the model-form term needs MuJoCo")
@pytest.mark.slow
def test_fit_tracked_basic_intervals_contain_the_stated_truth(tmp_path, capsys):
    """configs/fit_tracked_basic.yaml (twin-made data, rolling model): every 95% interval contains the truth stated
    in the file (2.7 deg, 30 mm, 21 ms); the output names the method and the residual diagnostics."""
    out = tmp_path / "fit"
    assert main(["fit", str(CONFIGS / "fit_tracked_basic.yaml"), "--json", "--out", str(out)]) == 0
    res = json.loads(capsys.readouterr().out)
    truth = {"platform.slope": math.radians(2.7), "object.r_small": 0.030, "time_offset[basic]": 0.021}
    for k, v in truth.items():
        lo, hi = res["ci95"][k]
        assert lo < v < hi, (k, lo, v, hi)
    unc = res["uncertainty"]
    assert unc["method"] == "ar1+model-form" and "AR(1) misfit" in unc["description"]
    assert set(unc["model_form"]["shift"]) == set(truth)
    assert unc["model_form"]["previous_scale"] == 1.0  # no residual structure: the issue-12 term stands unscaled
    assert set(unc["model_form"]["shifts"]) == {name for name, _ in _fit_stats.CONTACT_BRACKET}
    assert set(unc["model_form"]["amplitude"]) == set(unc["model_form"]["shifts"])
    assert "ar1+model-form-solref" in unc["candidates"]  # the issue-12 term, kept for comparison
    assert set(unc["diagnostics"]["basic"]) >= {"x", "y", "heading", "frames", "structured"}
    # the numbers docs/fit_design.md quotes for this command
    doc = (CONFIGS.parent / "docs" / "fit_design.md").read_text()
    deg, mm, ms = math.degrees, (lambda v: v * 1e3), (lambda v: v * 1e3)
    slope, rs, off = (res["ci95"][k] for k in truth)
    quoted = (
        f"slope {deg(res['params']['platform.slope']):.5f} deg, 95% [{deg(slope[0]):.4f}, {deg(slope[1]):.4f}],\n"
        f"r_small {mm(res['params']['object.r_small']):.4f} mm [{mm(rs[0]):.3f}, {mm(rs[1]):.3f}], offset "
        f"{ms(res['params']['time_offset[basic]']):.2f} ms [{ms(off[0]):.2f}, {ms(off[1]):.2f}]"
    )
    assert quoted in doc, quoted
    mf = unc["model_form"]["shift"]
    assert (
        f"({deg(mf['platform.slope']):.4f} deg, {mm(mf['object.r_small']):.4f} mm, {ms(mf['time_offset[basic]']):.2f} ms"
        in doc
    )
    report = (out / "report.md").read_text()
    assert "Intervals" in report and "Residual autocorrelation" in report
    assert (out / "residuals_basic.png").is_file()


@pytest.mark.skipif(not HAVE_TWIN, reason="needs MuJoCo")
@pytest.mark.slow
def test_twin_fit_native_central_differences():
    """configs/fit_tracked_twin.yaml on native MuJoCo with central differences (the default for twin fits on
    tracked runs): recovers the slope (truth 2.7 deg) as MJX's forward mode does (2.7006 +- 0.0017 deg,
    docs/fit_design.md), and its derivative agrees with a central difference of 10x the step."""
    from pdm.inverse import native as _fit_native

    problem = _fit.load_fit_spec(CONFIGS / "fit_tracked_twin.yaml")
    assert _fit_native.supported(problem) and problem.derivatives == "auto"
    res = _fit.fit(problem)
    assert res.converged, res.message
    assert abs(math.degrees(res.values["platform.slope"]) - 2.7) < 0.01
    assert 0.0005 < math.degrees(res.stderr["platform.slope"]) < 0.005
    full = _fit_native.native_full(problem)
    tr = problem.transform()
    z = tr.to_z(res.x)
    J = full(z, tr.arrays())[3]
    h = 10 * _fit_native.FD_REL_STEP * problem.free[0].scale
    rp = full(tr.to_z(res.x + h), tr.arrays())[2]
    rm = full(tr.to_z(res.x - h), tr.arrays())[2]
    J10 = (rp - rm) / (2 * h)
    # The twin's lateral position has sub-micrometre jitter (contact switching) that single entries of a finite
    # difference amplify; what the fit uses -- J^T J (the standard error) and J^T r -- agrees to 1%.
    err = np.linalg.norm(J[:, 0] - J10) / np.linalg.norm(J10)
    assert err < 0.05, err
    assert float(J[:, 0] @ J[:, 0]) == pytest.approx(float(J10 @ J10), rel=0.01)
    with pytest.raises(_fit.ConfigError, match="must be auto, forward or central"):
        _fit.build_fit_problem(
            problem.base,
            [str(CONFIGS / "data" / "tracked_short_twin.csv")],
            {"platform.slope": {}},
            model="twin",
            derivatives="backward",
        )


def test_discrepancy_term_shrinks_what_the_data_exclude_and_keeps_what_they_cannot_see():
    """Issue 22: a member whose residual pattern is large and absent from the data contributes (almost) nothing; a
    member whose pattern is below the noise keeps its prior shift; a misfit the data show is carried at its size.
    The Gram-matrix form gives the same term."""
    rng = np.random.default_rng(11)
    m = 400
    seen = rng.normal(size=m) * 1.0  # |pattern|^2 ~ 400 squared sigmas: clearly visible
    hidden = rng.normal(size=m) * 0.005  # |pattern|^2 ~ 0.01: invisible at unit noise
    shifts = np.array([[2.0, 0.0], [0.0, 3.0]])  # member 0 moves parameter 0, member 1 parameter 1
    noise = rng.normal(size=m)
    d = _fit_stats.discrepancy_term(shifts, [seen, hidden], noise, n_free=2)
    assert d.sd[0] < 0.2 * 2.0  # excluded by the data: at most ~ shift / |pattern| + the noise's projection
    assert d.sd[1] == pytest.approx(3.0, rel=0.05)  # not seen: the prior (amplitude 1) stands
    assert d.noise == pytest.approx(1.0, rel=0.15)
    d2 = _fit_stats.discrepancy_term(shifts, [seen, hidden], noise + 0.5 * seen, n_free=2)
    assert d2.amplitude[0] == pytest.approx(0.5, abs=0.1) and d2.sd[0] == pytest.approx(1.0, rel=0.2)
    g = _fit_stats.discrepancy_from_gram(
        shifts,
        np.array([[seen @ seen, seen @ hidden], [seen @ hidden, hidden @ hidden]]),
        np.array([seen @ noise, hidden @ noise]),
        float(noise @ noise),
        m,
        2,
    )
    np.testing.assert_allclose(g.covariance, d.covariance, rtol=1e-12)


def test_discrepancy_term_covers_a_linear_world_fixed_seed():
    """A linear fit y = J theta + sum_k a_k delta_k + noise with amplitudes a ~ N(0, 1) that the members' basis
    spans: the fitted theta's 95% interval with the statistical covariance alone covers far too rarely, with the
    discrepancy term about 95%."""
    rng = np.random.default_rng(12)
    m, n, K = 150, 2, 3
    t = np.linspace(0, 1, m)
    J = np.stack([t, t**2], 1) * 30.0
    delta = np.stack([np.sin(3 * t), t**3, np.cos(2 * t) - 0.5], 1) * 6.0  # partly absorbed by J, partly visible
    B = np.linalg.inv(J.T @ J)
    P = J @ B @ J.T
    shifts = (B @ J.T @ delta).T  # (K, n): the estimate's move per unit amplitude
    patterns = ((np.eye(m) - P) @ delta).T  # (K, m): what each member leaves in the residuals
    hit_stat, hit_mf = [], []
    for _ in range(400):
        a = rng.normal(size=K)
        e = rng.normal(size=m)
        y = delta @ a + e  # truth theta = 0
        th = B @ J.T @ y
        r = y - J @ th
        s2 = r @ r / (m - n)
        d = _fit_stats.discrepancy_term(shifts, patterns, r, n_free=n)
        se_stat = np.sqrt(np.diag(s2 * B))
        se_tot = np.sqrt(np.diag(s2 * B) + np.diag(d.covariance))
        hit_stat.append(np.abs(th) <= 1.96 * se_stat)
        hit_mf.append(np.abs(th) <= 1.96 * se_tot)
    cov_stat, cov_mf = np.mean(hit_stat, 0), np.mean(hit_mf, 0)
    assert np.all(cov_stat < 0.8), cov_stat
    assert np.all(cov_mf > 0.92) and np.all(cov_mf < 0.995), cov_mf

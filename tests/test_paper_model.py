"""The paper's model against the paper's own numbers (Sec. 5.1, (50), Table 3) and closed forms."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.special

import pdm
from pdm.models import paper as _paper


def test_basic_mass_radius_and_inertia_matrix(basic):
    g = pdm.paper_geometry(basic.object)
    assert float(g.M) == pytest.approx(1.618, abs=5e-4)  # Sec. 5.1: M' = 1.618 kg
    assert float(g.R) == pytest.approx(0.852, abs=5e-4)  # Sec. 5.1: R = 852 mm
    # (50): [[0.00099, 0, -0.000615], [0, 0.018, 0], [-0.000615, 0, 0.018]] kg m^2, printed to 2-3 digits:
    # 2% covers the printed rounding (0.00099 vs 0.000999 is 0.9%).
    paper50 = np.array([[0.00099, 0, -0.000615], [0, 0.018, 0], [-0.000615, 0, 0.018]])
    got = np.asarray(g.inertia_matrix())
    nz = paper50 != 0
    np.testing.assert_allclose(got[nz], paper50[nz], rtol=0.02)
    assert np.all(got[~nz] == 0)


def test_exact_inertia_is_close_to_50(basic):
    """The tilted-axle tensor (rolling model, twin) reproduces (50) too: its X-Z product is the axle's tilt."""
    got = np.asarray(pdm.tilted_geometry(basic.object).inertia_about_cog())
    paper50 = np.array([[0.00099, 0, -0.000615], [0, 0.018, 0], [-0.000615, 0, 0.018]])
    nz = paper50 != 0
    np.testing.assert_allclose(got[nz], paper50[nz], rtol=0.03)  # 2.3% on I_XZ: (50) ignores the width


@pytest.mark.parametrize("r_small_mm,R_mm", [(27.167, 560), (28.136, 640), (30, 852), (30.915, 1000), (31.847, 1200)])
def test_table3_radius_column(basic, r_small_mm, R_mm):
    p = pdm.replace(basic, {"object.r_small": r_small_mm * 1e-3})
    assert float(pdm.path_radius(p.object)) * 1e3 == pytest.approx(R_mm, abs=0.5)


def test_t_quarter_closed_form(basic):
    """t_{pi/2} = sqrt(R / 2K) int_0^{pi/2} sin^{-1/2} = sqrt(R / 2K) B(1/4, 1/2) / 2 (from (54), ds = R dtheta)."""
    d = _paper.dynamics(basic)
    expected = math.sqrt(float(d.geo.R) / (2 * float(d.K))) * scipy.special.beta(0.25, 0.5) / 2
    assert float(pdm.metrics(basic, "paper").t_quarter) == pytest.approx(expected, rel=1e-12)


def test_K_matches_53_and_a_matches_41(basic):
    g = pdm.paper_geometry(basic.object)
    rs, beta, gr = 0.030, math.radians(2.7), 9.80665
    M, R, xb, zb, IX, IXZ = (float(v) for v in (g.M, g.R, g.x_bar, g.z_bar, g.I_X, g.I_XZ))
    K = (R + xb) * zb * rs * M * gr * math.sin(beta) / (IXZ * rs + IX * R + M * zb * rs * (R + xb))
    q = pdm.paper_quantities(basic, jnp.array([0.0, 1.0]))
    np.testing.assert_allclose(np.asarray(q.a), [K, K * math.cos(1.0)], rtol=1e-12)
    # (49) with (48) corrected to mu M' g cos(beta): mu >= f_sum / (M' g cos beta) must equal (49)'s expression
    np.testing.assert_allclose(
        np.asarray(q.mu_bound), np.asarray(q.friction_sum) / (M * gr * math.cos(beta)), rtol=1e-12
    )


def test_velocity_follows_54(basic):
    """The time-stepped paper trajectory keeps V = R theta' on (54), V = sqrt(2 R K sin theta) (RK4, 1e-9)."""
    tr = pdm.simulate(basic, "paper")
    th = np.asarray(tr.theta)
    first = th <= np.pi
    v = np.asarray(tr.theta_dot)[first] * 0.852
    v54 = np.asarray(pdm.paper_quantities(basic, tr.theta).V)[first]
    np.testing.assert_allclose(v, v54, atol=1e-9)


def test_paper_path_is_the_circle(basic):
    m = pdm.metrics(basic, "paper")
    assert float(m.R_max) == pytest.approx(0.852) and float(m.d_max) == 0.0
    tr = pdm.simulate(basic, "paper")
    d = np.asarray(jnp.hypot(tr.small_center[:, 0] + 0.852, tr.small_center[:, 1]))
    np.testing.assert_allclose(d, 0.852, rtol=1e-12)
    _ = jax

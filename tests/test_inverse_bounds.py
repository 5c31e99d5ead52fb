"""Free-parameter bounds come from the validity rules (pdm.core.params.bounds_of; issue 20): a fit, a design and
the robust stage never step where core.params.RULES refuse."""

import math

import pytest

from pdm.core.errors import ConfigError
from pdm.core.params import Params, bounds_of, replace
from pdm.inverse.design_spec import _default_design_bounds
from pdm.inverse.free import default_bounds, make_free
from pdm.inverse.robust import _box


def test_bounds_of_reads_the_rules():
    assert bounds_of("platform.slope") == (0.0, math.pi / 4)
    assert bounds_of("object.r_small") == (1e-3, 1.0)
    assert bounds_of("object.axle_length") == (1e-3, 10.0)
    assert bounds_of("contact.mu_static") == (0.0, 2.0)
    assert bounds_of("object.axle_radius") == (0.0, None)  # only "positive": no upper rule
    # every finite bound is where the rule changes its verdict: just inside is accepted, just outside refused
    p = replace(Params(), {"object.axle_radius": 1e-4})
    for path, inside, outside in (("platform.slope", math.pi / 4, math.pi / 4 + 1e-9), ("object.r_small", 1e-3, 9e-4)):
        replace(p, {path: inside})
        with pytest.raises(ConfigError):
            replace(p, {path: outside})


def test_fit_default_bounds_stop_at_the_rules_45_deg():
    lo, hi = default_bounds("platform.slope")
    assert (lo, hi) == (0.0, math.pi / 4)  # was (0, 90 deg): a fit could step past the rules
    assert default_bounds("time_offset[run]") == (-0.2, 0.2)
    f = make_free("contact.rolling_resistance", 0.001)
    assert (f.lower, f.upper) == (0.0, 0.5)


def test_design_and_robust_bounds_stay_inside_the_rules():
    assert _default_design_bounds("platform.slope", math.radians(2.7)) == (math.radians(0.1), math.pi / 4)
    assert _default_design_bounds("object.r_small", 0.03) == (0.015, 0.06)
    assert _default_design_bounds("contact.mu_static", 1.5) == (0.0, 2.0)  # 2 x base would be 3
    lo, hi = _box({"object.r_small": (0.0, 0.036), "platform.slope": (0.01, 1.0)})
    assert lo.tolist() == [1e-3, 0.01] and hi.tolist() == [0.036, math.pi / 4]

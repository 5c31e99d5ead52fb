"""core.jsonsafe: the one rule for numbers in --json outputs (non-finite -> null, integers stay integers)."""

import json
import math

import numpy as np

from pdm.core.jsonsafe import json_number, json_safe


def test_non_finite_numbers_become_null_and_the_rest_keep_their_type():
    doc = {"a": math.nan, "b": np.float64(np.inf), "c": np.int64(3), 4: [1.5, True, None, "x", (np.float32(2.0),)]}
    out = json_safe(doc)
    assert out == {"a": None, "b": None, "c": 3, "4": [1.5, True, None, "x", [2.0]]}
    assert isinstance(out["c"], int) and isinstance(out["4"][1], bool)
    json.dumps(out, allow_nan=False)  # strict JSON: raises if anything non-finite is left
    assert json_number(np.float64(-math.inf)) is None and json_number("2.5") == 2.5

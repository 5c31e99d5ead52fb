"""Sweep specs (validated mappings) and their expansion into combinations: pure, no file access."""

from .expand import expand_spec as expand_spec
from .expand import from_unit as from_unit
from .expand import salib_problem as salib_problem
from .expand import sample_table as sample_table
from .spec import ParamSpec as ParamSpec
from .spec import SweepSpec as SweepSpec
from .spec import build_spec as build_spec

"""The ``parameters:`` block of a sweep spec: one :class:`ParamSpec` per swept parameter (values, or a range with
its distribution), and the fixed ``value:`` overrides (pure; :mod:`pdm.sweep.spec` validates the rest of a spec).

Every error is a one-line :class:`~pdm.ConfigError` naming the entry (``parameters.<path>.<key>``), the value and
the rule.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.config import MATERIAL_PATH, config_paths, parse_value, unknown_path_error
from ..core.errors import ConfigError
from ..core.names import check_choice, did_you_mean
from ..core.params import field_info
from ..core.units import parse_quantity

__all__ = ["DISTRIBUTIONS", "PARAM_KEYS", "ParamSpec", "parse_parameters"]

DISTRIBUTIONS = ("uniform", "log_uniform_values", "normal")


PARAM_KEYS = ("values", "value", "min", "max", "distribution", "mu", "sigma", "num")


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """One swept parameter. Numeric values and bounds are SI; ``values`` of ``object.material`` are names."""

    path: str
    values: tuple | None = None
    low: float | None = None
    high: float | None = None
    distribution: str = "uniform"
    mu: float | None = None
    sigma: float | None = None
    num: int | None = None

    @property
    def categorical(self) -> bool:
        return self.path == MATERIAL_PATH

    def grid_values(self) -> np.ndarray:
        """The grid points (grid method)."""
        if self.values is not None:
            return np.asarray(self.values, dtype=object if self.categorical else float)
        if self.distribution == "log_uniform_values":
            return np.geomspace(self.low, self.high, self.num)
        return np.linspace(self.low, self.high, self.num)

    def from_unit(self, u) -> np.ndarray:
        """Map uniform samples ``u`` in [0, 1) to values (inverse CDF of the distribution)."""
        u = np.asarray(u, dtype=float)
        if self.values is not None:
            k = len(self.values)
            idx = np.clip((u * k).astype(np.int64), 0, k - 1)
            return np.asarray(self.values, dtype=object if self.categorical else float)[idx]
        if self.distribution == "uniform":
            return self.low + u * (self.high - self.low)
        if self.distribution == "log_uniform_values":
            return np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low)))
        from scipy.stats import norm

        a = 0.0 if self.low is None else norm.cdf((self.low - self.mu) / self.sigma)
        b = 1.0 if self.high is None else norm.cdf((self.high - self.mu) / self.sigma)
        q = np.clip(a + u * (b - a), 1e-15, 1 - 1e-15)
        x = self.mu + self.sigma * norm.ppf(q)
        if self.low is not None or self.high is not None:
            x = np.clip(x, -np.inf if self.low is None else self.low, np.inf if self.high is None else self.high)
        return x

    def bounds(self) -> tuple[float, float]:
        """[low, high] of a range (for SALib's problem); for normal without bounds mu -/+ 3 sigma."""
        if self.values is not None:
            return (0.0, float(len(self.values)))
        if self.distribution == "normal":
            lo = self.mu - 3 * self.sigma if self.low is None else self.low
            hi = self.mu + 3 * self.sigma if self.high is None else self.high
            return (lo, hi)
        return (self.low, self.high)


def _as_int(field: str, v, minimum: int = 0) -> int:
    ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v == int(v) and v >= minimum
    if not ok or abs(v) > 2**62:
        raise ConfigError(field, v, f"must be an integer >= {minimum}")
    return int(v)


def parse_parameters(raw_params, method: str, materials: Mapping) -> tuple[list[ParamSpec], dict[str, Any]]:
    """``parameters:`` -> (the swept parameters, the fixed ``value:`` overrides by path, as written)."""
    if not isinstance(raw_params, Mapping):
        raise ConfigError("parameters", raw_params, "must be a mapping: dotted path -> {values:|value:|min:/max:}")
    swept: list[ParamSpec] = []
    fixed: dict[str, Any] = {}
    for path, body in raw_params.items():
        r = _parse_param(str(path), body, method, materials)
        if isinstance(r, ParamSpec):
            swept.append(r)
        else:
            fixed[str(path)] = r[1]
    return swept, fixed


def _parse_param(path: str, body, method: str, materials: Mapping) -> ParamSpec | tuple[str, Any]:
    """One entry of ``parameters`` -> a ParamSpec, or ("fixed", raw value) for ``value:``."""
    field = f"parameters.{path}"
    _check_param_entry(path, body, field)
    static = path != MATERIAL_PATH and field_info(path)["static"]

    def parse(key, raw):
        if path == MATERIAL_PATH:
            if not isinstance(raw, str) or raw not in materials:
                known = ", ".join(sorted(materials)) or "none found"
                raise ConfigError(f"{field}.{key}", raw, f"is not in materials.yaml (known: {known})")
            return raw
        if static:
            return parse_value(path, raw)
        return parse_quantity(raw, field_info(path)["dim"], f"{field}.{key}")

    if "value" in body:
        _only_key(body, "value", field)
        parse("value", body["value"])
        return ("fixed", body["value"])
    if static:
        raise ConfigError(field, dict(body), "is a static (compile-time) setting: only value: is allowed")
    if "values" in body:
        _only_key(body, "values", field)
        raw = body["values"]
        if not isinstance(raw, list) or not raw:
            raise ConfigError(f"{field}.values", raw, "must be a non-empty list")
        vals = tuple(parse(f"values[{i}]", r) for i, r in enumerate(raw))
        if len(set(vals)) != len(vals):
            raise ConfigError(f"{field}.values", raw, "must be distinct")
        return ParamSpec(path, values=vals)
    if path == MATERIAL_PATH:
        raise ConfigError(field, dict(body), "is categorical: give values: [names...] or value: name")
    return _parse_range(path, body, method, field, parse)


def _check_param_entry(path: str, body, field: str) -> None:
    """A ``parameters`` entry's shape: a known path, a mapping of known keys, exactly one of values:, value:, or a
    range (min:/max:, mu:/sigma:)."""
    if path not in config_paths():
        raise unknown_path_error(field, body, [f"parameters.{p}" for p in config_paths()])
    if not isinstance(body, Mapping):
        raise ConfigError(field, body, "must be a mapping with values:, value:, or min:/max: (and distribution:)")
    for k in body:
        if k not in PARAM_KEYS:
            raise ConfigError(f"{field}.{k}", body[k], f"is not a parameter key{did_you_mean(k, PARAM_KEYS)}")
    kinds = [k for k in ("values", "value") if k in body] + (
        ["range"] if {"min", "max", "mu", "sigma"} & set(body) else []
    )
    if len(kinds) != 1:
        raise ConfigError(field, dict(body), "needs exactly one of values:, value:, or min:/max: (or mu:/sigma:)")


def _only_key(body: Mapping, key: str, field: str) -> None:
    """``values:`` and ``value:`` stand alone in their entry."""
    extra = set(body) - {key}
    if extra:
        raise ConfigError(f"{field}.{sorted(extra)[0]}", body[sorted(extra)[0]], f"not allowed with {key}:")


def _parse_range(path: str, body: Mapping, method: str, field: str, parse) -> ParamSpec:
    """A range entry: ``min:``/``max:`` with ``distribution:`` uniform | log_uniform_values, or ``mu:``/``sigma:``
    with distribution normal (min/max optionally truncate); a grid needs ``num:`` and cannot grid a normal.
    ``parse(key, raw)`` reads one value of the entry (SI)."""
    dist = body.get("distribution", "uniform")
    check_choice(f"{field}.distribution", dist, DISTRIBUTIONS)
    lo = parse("min", body["min"]) if "min" in body else None
    hi = parse("max", body["max"]) if "max" in body else None
    mu = sigma = None
    if dist == "normal":
        if "mu" not in body or "sigma" not in body:
            raise ConfigError(
                field, dict(body), "distribution normal needs mu: and sigma: (min:/max: optionally truncate)"
            )
        mu, sigma = parse("mu", body["mu"]), parse("sigma", body["sigma"])
        if not sigma > 0:
            raise ConfigError(f"{field}.sigma", body["sigma"], "must be positive")
        if method == "grid":
            raise ConfigError(f"{field}.distribution", dist, "normal cannot be gridded: use values: or min:/max:/num:")
    else:
        for k in ("mu", "sigma"):
            if k in body:
                raise ConfigError(f"{field}.{k}", body[k], "only for distribution: normal")
        if lo is None or hi is None:
            raise ConfigError(field, dict(body), "needs both min: and max:")
    if lo is not None and hi is not None and not lo < hi:
        raise ConfigError(f"{field}.max", body["max"], f"must be greater than min ({body['min']!r})")
    if dist == "log_uniform_values" and not lo > 0:
        raise ConfigError(f"{field}.min", body["min"], "must be positive for log_uniform_values")
    num = None
    if method == "grid":
        if "num" not in body:
            raise ConfigError(field, dict(body), "a grid over min:/max: needs num: (number of points), or give values:")
        num = _as_int(f"{field}.num", body["num"], 2)
    elif "num" in body:
        raise ConfigError(f"{field}.num", body["num"], f"only for method grid (method is {method})")
    return ParamSpec(path, low=lo, high=hi, distribution=dist, mu=mu, sigma=sigma, num=num)

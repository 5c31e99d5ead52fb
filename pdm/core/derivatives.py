"""Derivative rules written once, so that a Jacobian of k parameters costs a small matrix product per tangent
instead of k passes through a model's quadratures, roots and searches.

* :func:`gradient_rule` -- a scalar function of a short vector z: its tangent is grad f(z) . dz, the gradient taken
  once per row by reverse mode on the primal side (a cost of a few evaluations, whatever k is);
* :func:`plain_ad` -- a switch, read at trace time, that makes every rule of this package (this module's and
  :func:`pdm.core.motion.swing_times`) step aside: AD then differentiates the computation itself. It is the test
  oracle of the rules (tests/test_gradients.py), never the default.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable

import jax
import jax.numpy as jnp

__all__ = ["gradient_rule", "plain_ad", "plain_ad_active"]

_PLAIN_AD = False


@contextlib.contextmanager
def plain_ad():
    """Within this block, functions traced use plain AD instead of the derivative rules (slower; the oracle)."""
    global _PLAIN_AD
    saved, _PLAIN_AD = _PLAIN_AD, True
    try:
        yield
    finally:
        _PLAIN_AD = saved


def plain_ad_active() -> bool:
    return _PLAIN_AD


def gradient_rule(f: Callable) -> Callable:
    """``f`` (z (m,) -> scalar) with the derivative rule df = grad f(z) . dz, grad f by one reverse pass on the
    primal side: under forward mode with k tangents the rule costs one m-term dot product per tangent. ``f`` must
    not close over traced values (everything it reads comes in through z)."""
    rule = jax.custom_jvp(f)

    @rule.defjvp
    def _jvp(primals, tangents):
        (z,), (dz,) = primals, tangents
        y, gz = jax.value_and_grad(f)(z)
        return y, jnp.sum(gz * dz, axis=-1)

    def call(z):
        return f(z) if _PLAIN_AD else rule(z)

    return call

"""The one door through which a compiled kernel may be kept across processes (no files here).

JAX's persistent compilation cache answers only after a function has been traced and lowered: for the rolling
model's chunk of ``pdm-sim run`` that is about 1 s of Python on 2 cores in every process. A *kernel store* keeps
the lowered program itself (``jax.export``), so that a later process reads it back instead of tracing it. The
numerics do not know where programs are kept: the batch engine calls :func:`call`, which runs the function
directly unless the caller -- an entry point, through :func:`kept` -- has installed a store
(:class:`pdm.io.kernels.FileKernelStore`, the one that touches files).

>>> import jax.numpy as jnp
>>> call("double", lambda x: 2 * x, "", jnp.ones(2))  # no store installed: a plain call
Array([2., 2.], dtype=float32)
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Callable, Iterator
from typing import Protocol

__all__ = ["KernelStore", "call", "kept"]


class KernelStore(Protocol):
    """Where kernels are kept. ``call(name, fun, statics, *args)`` returns ``fun(*args)``, through a kept program
    where it has one (or makes one); ``name`` and ``statics`` (the text of the static arguments bound into
    ``fun``) must together say everything that changes the traced program besides the inputs' types and pdm's
    source."""

    def call(self, name: str, fun: Callable, statics: str, *args): ...


_STORE: contextvars.ContextVar[KernelStore | None] = contextvars.ContextVar("pdm_kernel_store", default=None)


@contextlib.contextmanager
def kept(store: KernelStore | None) -> Iterator[None]:
    """Within this block, :func:`call` goes through ``store`` (None: directly, as outside the block)."""
    token = _STORE.set(store)
    try:
        yield
    finally:
        _STORE.reset(token)


def call(name: str | None, fun: Callable, statics: str, *args):
    """``fun(*args)``: through the installed store when there is one and the kernel has a ``name`` (None: a
    kernel that must not be kept, e.g. a model defined outside pdm, whose source is not in any key)."""
    store = _STORE.get()
    if store is None or name is None:
        return fun(*args)
    return store.call(name, fun, statics, *args)

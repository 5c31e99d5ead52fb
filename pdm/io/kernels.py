"""Kernels kept on disk: a warm process loads a compiled kernel instead of tracing, lowering and compiling it.

The store behind :func:`pdm.core.kernels.call` (installed by the entry points that answer one question, e.g.
``pdm-sim run``). JAX's persistent compilation cache answers only after a function has been traced and lowered --
for the rolling model's chunk about 1 s of Python on 2 cores, in every process. The first process here compiles
the function ahead of time (``jit(...).lower(...).compile()``) and keeps the executable
(``jax.experimental.serialize_executable``) beside the compilation cache (``<cache dir>/pdm-kernels/``); every
later process loads it and calls it. Cold and warm processes run the same executable, so their numbers are the
same bits.

An entry's key (its file name, a SHA-256) covers the kernel's name and static arguments, the tree, shapes, dtypes
and weak types of its inputs, the JAX and jaxlib versions, the platform and the host CPU's model and feature flags
(an executable is machine code for them), the float64 switch and a hash of the pdm package's source: a change to
any of them is a new entry, never an old program. An entry is checked when it is read -- the format line, the
full key text (not only the file name), the SHA-256 of the payload -- and anything that fails (stale, truncated,
corrupt, unreadable) is ignored and rebuilt in place. Like the compilation cache, which also holds executables,
the folder must be one you trust: loading an executable runs its code.

Off when the compilation cache is off (``PDM_JAX_CACHE=''``, or no :func:`~pdm.core.jaxsetup.setup_jax`), with
``PDM_KERNEL_CACHE=0``, under a JAX transformation (traced inputs: the call is inlined as usual), with more than
one local device (the engine then places or shards chunks per device), and for a kernel XLA cannot serialise.

Why the executable and not ``jax.export`` (a portable StableHLO program, tried first): calling an exported
program lowers it again, initialises LAPACK (an import of ``scipy.linalg``: 0.13 s) and looks it up in the
compilation cache; measured on 2 cores, a warm ``pdm-sim run --model paper`` spent 0.27 s in the kernel calls
that way against 0.03 s loading the executable (benchmarks/README.md, issue 30).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
import platform
from collections.abc import Callable
from pathlib import Path

import jax
import jaxlib
import numpy as np
from jax.experimental import serialize_executable

from .files import WriteError, atomic_write, read_bytes

__all__ = ["FORMAT", "MAX_ENTRY_BYTES", "SUBDIR", "FileKernelStore", "host_cpu", "source_hash", "store"]

#: First line of every entry; a new layout gets a new number (old entries are then ignored and rebuilt).
FORMAT = b"pdm-kernel 3\n"
SUBDIR = "pdm-kernels"
#: An entry larger than this is not read (the rolling model's chunk: ~1.7 MB).
MAX_ENTRY_BYTES = 64 << 20


@functools.cache
def source_hash() -> str:
    """SHA-256 of every ``.py`` file of the pdm package (relative path and bytes): any edit is a new key."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _spec(x) -> jax.ShapeDtypeStruct:
    """The input type JAX gives ``x`` when it is passed to a jitted function (a Python scalar is weakly typed)."""
    weak = type(x) in (int, float, complex)  # not np.float64, a float subclass that JAX types strongly
    if isinstance(x, jax.Array):
        weak = bool(getattr(x, "weak_type", False))
    return jax.ShapeDtypeStruct(np.shape(x), jax.numpy.result_type(x), weak_type=weak)


@functools.cache
def host_cpu() -> str:
    """The host CPU's model and feature flags (Linux ``/proc/cpuinfo``; elsewhere :func:`platform.processor`):
    an executable compiled for one CPU may use instructions another lacks."""
    try:
        lines = Path("/proc/cpuinfo").read_text(errors="replace").splitlines()
    except OSError:
        return f"{platform.machine()} {platform.processor()}"
    keep = [ln.split(":", 1)[1].strip() for ln in lines if ln.split(":", 1)[0].strip() in ("model name", "flags")]
    return hashlib.sha256("\n".join(sorted(set(keep))).encode()).hexdigest()


class FileKernelStore:
    """A :class:`pdm.core.kernels.KernelStore` in ``folder`` (one file per kernel and input types)."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self._loaded: dict[str, Callable] = {}  # key -> the loaded executable (one read per process)

    def key_text(self, name: str, statics: str, tree, specs) -> str:
        device = jax.devices()[0]
        return json.dumps(
            {
                "format": FORMAT.decode().strip(),
                "name": name,
                "statics": statics,
                "tree": str(tree),
                "inputs": [[list(s.shape), str(s.dtype), bool(s.weak_type)] for s in specs],
                "jax": jax.__version__,
                "jaxlib": jaxlib.__version__,
                "platform": [device.platform, device.client.platform_version, device.device_kind],
                "host_cpu": host_cpu(),
                "x64": bool(jax.config.jax_enable_x64),
                "matmul_precision": str(jax.config.jax_default_matmul_precision),
                "pdm_source": source_hash(),
            },
            sort_keys=True,
        )

    def entry_path(self, name: str, statics: str, *args) -> Path:
        """Where the kernel for these arguments is kept."""
        leaves, tree = jax.tree_util.tree_flatten(args)
        text = self.key_text(name, statics, tree, [_spec(x) for x in leaves])
        return self.folder / f"{hashlib.sha256(text.encode()).hexdigest()}.bin"

    def _read(self, path: Path, text: str):
        """The loaded executable of an entry, or None (missing, stale, truncated, corrupt: the caller rebuilds it)."""
        if not path.is_file():
            return None
        try:
            blob = read_bytes(path, "kernel cache entry", MAX_ENTRY_BYTES)
            head, sep, rest = blob.partition(b"\n")
            if head + sep != FORMAT:
                return None
            header_line, sep, payload = rest.partition(b"\n")
            header = json.loads(header_line)
            if not sep or header.get("key") != text or header.get("sha256") != hashlib.sha256(payload).hexdigest():
                return None
        except (ValueError, OSError, UnicodeDecodeError, AttributeError):
            return None
        return _load(payload)  # verified above: our own bytes, as the key says

    def _write(self, path: Path, text: str, payload: bytes) -> None:
        header = json.dumps({"key": text, "sha256": hashlib.sha256(payload).hexdigest()}).encode()
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            # not fsynced: an entry lost to a power cut is rebuilt; atomic against a killed or concurrent writer
            atomic_write(path, FORMAT + header + b"\n" + payload, fsync=False, mark=False)
        except (OSError, WriteError):  # a read-only or full cache folder: the kernel still runs, it is not kept
            pass

    def _build(self, fun: Callable, tree, specs, leaves, key: str, path: Path, text: str):
        """Compile ``fun`` ahead of time and keep its executable, verified: the entry is loaded back and called on
        ``leaves``, and kept only if it gives the compiled function's bits. An executable that JAX's persistent
        compilation cache answered serialises without its code on CPU (measured: it loads, then fails with
        "Function ... not found"), so a program the cache knows is compiled once more under a fresh name -- a
        new cache key, a real compile -- before it is given up."""

        def flat(*xs):
            return fun(*jax.tree_util.tree_unflatten(tree, xs))

        first = None
        for attempt in range(2):
            flat.__name__ = f"pdm_kernel_{key[:16]}" + (f"_{os.urandom(4).hex()}" if attempt else "")
            compiled = jax.jit(flat).lower(*specs).compile()
            first = first or compiled
            try:
                payload = pickle.dumps(serialize_executable.serialize(compiled))
            except (ValueError, NotImplementedError, TypeError, pickle.PicklingError):
                return first  # e.g. constants XLA cannot serialise: compiled in every process, as without a store
            if _same(_load(payload), compiled, leaves):
                self._write(path, text, payload)
                return compiled
        return first

    def call(self, name: str, fun: Callable, statics: str, *args):
        leaves, tree = jax.tree_util.tree_flatten(args)
        if jax.local_device_count() != 1 or any(isinstance(x, jax.core.Tracer) for x in leaves):
            return fun(*args)
        specs = [_spec(x) for x in leaves]
        text = self.key_text(name, statics, tree, specs)
        key = hashlib.sha256(text.encode()).hexdigest()
        run = self._loaded.get(key)
        if run is not None:
            return run(*leaves)
        path = self.folder / f"{key}.bin"
        run = self._read(path, text)
        if run is not None:
            try:  # the first call of a loaded entry is its last check: one that does not run is rebuilt
                out = jax.block_until_ready(run(*leaves))
            except (jax.errors.JaxRuntimeError, RuntimeError, TypeError, ValueError):
                run = None
            else:
                self._loaded[key] = run
                return out
        run = self._loaded[key] = self._build(fun, tree, specs, leaves, key, path, text)
        return run(*leaves)


def _load(payload: bytes):
    """The executable of an entry's payload, loaded, or None."""
    try:
        exe, in_tree, out_tree = pickle.loads(payload)
        return serialize_executable.deserialize_and_load(exe, in_tree, out_tree)
    except Exception:  # unpickling and XLA's loader raise many kinds: any means not kept
        return None


def _same(loaded, compiled, leaves) -> bool:
    """Whether ``loaded`` runs and gives ``compiled``'s outputs to the bit (NaN where NaN). An executable without
    its code fails only when its outputs are read (dispatch is asynchronous): they are read inside the check."""
    if loaded is None:
        return False
    try:
        a = [np.asarray(x) for x in jax.tree_util.tree_leaves(loaded(*leaves))]
        b = [np.asarray(x) for x in jax.tree_util.tree_leaves(compiled(*leaves))]
    except (jax.errors.JaxRuntimeError, RuntimeError, TypeError, ValueError):
        return False
    return len(a) == len(b) and all(np.array_equal(x, y, equal_nan=x.dtype.kind in "fc") for x, y in zip(a, b))


def store() -> FileKernelStore | None:
    """The store beside the compilation cache (``<cache dir>/pdm-kernels``), or None when kernels are not kept
    (no compilation cache, or ``PDM_KERNEL_CACHE=0``)."""
    if os.environ.get("PDM_KERNEL_CACHE", "1") == "0":
        return None
    cache = jax.config.jax_compilation_cache_dir
    return _store_in(str(Path(cache) / SUBDIR)) if cache else None


@functools.cache
def _store_in(folder: str) -> FileKernelStore:
    # one store per folder and process: a second run in the same process reuses the loaded executables
    return FileKernelStore(Path(folder))

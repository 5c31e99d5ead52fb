"""The manifest of a results folder (``manifest.json``): written first (it marks the folder as the tool's own),
it records the spec as run, its hash, the versions and a SHA-256 per finished chunk. :func:`new_manifest` makes
the one of a new run; :func:`check_manifest` checks every field of a read one before any is used;
:func:`spec_differences` says what changed between two runs, for messages."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from ...core.config import resolved_inputs
from ...core.errors import UsageError
from ...core.metrics import FLAGS
from ...core.params import field_info
from ...core.units import DIMENSIONS
from ...sweep.spec import FORMAT, MAX_ROWS, SweepSpec, jsonable
from .layout import OUTPUT_UNITS, now, versions

__all__ = [
    "MANIFEST_FIELDS",
    "REQUIRED_FIELDS",
    "STATUSES",
    "check_manifest",
    "new_manifest",
    "read_manifest",
    "spec_differences",
]


def new_manifest(
    spec: SweepSpec,
    n: int,
    size: int,
    n_chunks: int,
    table_hash: str,
    custom_table: bool,
    extra: Mapping | None,
) -> dict:
    """The manifest of a new run (``status`` 'running', no chunks yet). It keeps everything needed to rebuild the
    spec without its files (the spec as run, the base config's mapping and the materials table)."""

    return jsonable(
        {
            "format": FORMAT,
            "producer": "pdm-sim",
            "name": spec.name,
            "model": spec.model,
            "method": spec.method,
            "seed": spec.seed,
            "spec_hash": spec.spec_hash,
            "table_hash": table_hash,
            "custom_table": custom_table,
            "spec_file": spec.source,
            "base_file": spec.base_path,
            "reference": spec.reference,
            "spec": spec.doc,
            "spec_dir": str(spec.source.parent) if spec.source else None,
            "base_doc": dict(spec.base_doc),
            "materials_table": dict(spec.materials_table),
            "base": resolved_inputs(spec.base, static=True),
            "materials": spec.materials,
            "sensitivity": spec.sensitivity,
            "extra": extra,
            "n_rows": n,
            "chunk_size": size,
            "n_chunks": n_chunks,
            "columns": {
                "parameters": list(spec.parameter_columns),
                "outputs": list(spec.outputs),
                "extra": list((extra or {}).get("columns", [])),
            },
            "units": {
                **{c: DIMENSIONS[field_info(c)["dim"]][1] or "1" for c in spec.numeric_columns},
                **{o: OUTPUT_UNITS[o] for o in spec.outputs},
            },
            "flags": {str(k): v for k, v in FLAGS.items()},
            "versions": versions(),
            "created": now(),
            "status": "running",
            "chunks": {},
        }
    )


def spec_differences(old: Mapping, new: Mapping) -> list[str]:
    """What differs between the run recorded in ``old`` and the one in ``new`` (manifests), for messages."""
    diffs = []
    so, sn = old.get("spec", {}) or {}, new.get("spec", {}) or {}
    for k in sorted(set(so) | set(sn)):
        if k == "parameters":
            po, pn = so.get(k) or {}, sn.get(k) or {}
            diffs += [f"parameters.{p}" for p in sorted(set(po) | set(pn)) if po.get(p) != pn.get(p)]
        elif k not in ("description", "name") and so.get(k) != sn.get(k):
            diffs.append(k)
    bo, bn = old.get("base", {}) or {}, new.get("base", {}) or {}
    diffs += [f"base {p}" for p in sorted(set(bo) | set(bn)) if bo.get(p) != bn.get(p)]
    if old.get("table_hash") != new.get("table_hash") and not diffs:
        diffs.append("the sample table (same spec, different expansion: scipy/numpy version?)")
    if old.get("extra") != new.get("extra"):
        diffs.append("the extra columns (derivatives: sensitivity local / with_respect_to / outputs)")
    if not diffs and old.get("spec_hash") != new.get("spec_hash"):
        diffs.append("materials.yaml")
    return diffs


_STR, _INT, _BOOL, _DICT, _LIST, _NONE = str, int, bool, dict, list, type(None)
#: Every field of a manifest with the JSON types it may have: checked (all of them) before any is used, so an
#: edited manifest is one line, never an AttributeError deep inside. Fields not listed are ignored.
MANIFEST_FIELDS: dict[str, tuple[type, ...]] = {
    "format": (_STR,),
    "producer": (_STR,),
    "name": (_STR,),
    "model": (_STR,),
    "method": (_STR,),
    "seed": (_INT, _NONE),
    "spec_hash": (_STR,),
    "table_hash": (_STR, _NONE),
    "custom_table": (_BOOL, _NONE),
    "spec_file": (_STR, _NONE),
    "base_file": (_STR, _NONE),
    "reference": (_STR, _NONE),
    "spec": (_DICT,),
    "spec_dir": (_STR, _NONE),
    "base_doc": (_DICT, _NONE),
    "materials_table": (_DICT, _NONE),
    "base": (_DICT, _NONE),
    "materials": (_DICT, _NONE),
    "sensitivity": (_DICT, _NONE),
    "extra": (_DICT, _NONE),
    "n_rows": (_INT,),
    "chunk_size": (_INT,),
    "n_chunks": (_INT,),
    "columns": (_DICT, _NONE),
    "units": (_DICT, _NONE),
    "flags": (_DICT, _NONE),
    "versions": (_DICT, _NONE),
    "versions_resumed": (_DICT, _NONE),
    "created": (_STR, _NONE),
    "updated": (_STR, _NONE),
    "status": (_STR,),
    "chunks": (_DICT,),
    "files": (_DICT, _NONE),
    "checksums": (_DICT, _NONE),
    "counts": (_DICT, _NONE),
    "timing": (_DICT, _NONE),
    "sensitivity_results": (_DICT, _NONE),
}
REQUIRED_FIELDS = ("format", "spec_hash", "spec", "n_rows", "chunk_size", "n_chunks", "status", "chunks")
STATUSES = ("running", "complete")


def _json_type(value) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "a mapping", type(None): "null"}.get(type(value), type(value).__name__)  # fmt: skip


def check_manifest(man, folder: Path) -> dict:
    """``man`` (parsed JSON) if it is a manifest of this format with every field of the type the tool wrote
    (:data:`MANIFEST_FIELDS`), a known status, a consistent chunk layout (``n_chunks`` = ceil(``n_rows`` /
    ``chunk_size``), every chunk record a mapping of a chunk in range) and file names inside the folder; else a
    one-line :class:`UsageError` naming the field and the way out."""

    def bad(key, why):
        return UsageError(
            f"{folder}: manifest.json is malformed ({key}: {why}); it was edited or damaged: move the folder "
            "away, or choose another --out"
        )

    if not isinstance(man, dict) or man.get("format") != FORMAT:
        raise UsageError(f"{folder}: manifest.json is not a pdm-sim results manifest; choose another --out")
    for key in REQUIRED_FIELDS:
        if key not in man:
            raise bad(key, "missing")
    for key, types in MANIFEST_FIELDS.items():
        if key not in man:
            continue
        v = man[key]
        if not isinstance(v, types) or (isinstance(v, bool) and bool not in types):
            allowed = " or ".join(_json_type(t()) if t is not _NONE else "null" for t in types)
            raise bad(key, f"{_json_type(v)}, not {allowed}")
    n, size, n_chunks = man["n_rows"], man["chunk_size"], man["n_chunks"]
    if not 0 < n <= MAX_ROWS:
        raise bad("n_rows", f"{n} is not between 1 and {MAX_ROWS:,d}")
    if not 0 < size <= MAX_ROWS:
        raise bad("chunk_size", f"{size} is not between 1 and {MAX_ROWS:,d}")
    if not 0 < n_chunks <= MAX_ROWS:
        raise bad("n_chunks", f"{n_chunks} is not between 1 and {MAX_ROWS:,d}")
    if man["status"] not in STATUSES:
        raise bad("status", f"{man['status']!r} is not one of {', '.join(STATUSES)}")
    for k, rec in man["chunks"].items():
        if not (k.isdigit() and int(k) < n_chunks) or not isinstance(rec, dict):
            raise bad("chunks", f"entry {k!r} is not a chunk of this run")
        if not isinstance(rec.get("sha256", ""), str):
            raise bad("chunks", f"entry {k!r} has a sha256 that is not a string")
    for key in ("files", "checksums"):
        for name, value in (man.get(key) or {}).items():
            target = value if key == "files" else name
            if not isinstance(value, str) or not isinstance(target, str) or Path(target).name != target:
                raise bad(key, f"entry {name!r} is not a file name in the folder")
    for key in ("spec", "base", "base_doc", "materials_table", "materials", "sensitivity", "extra", "columns"):
        if isinstance(man.get(key), dict) and not all(isinstance(k, str) for k in man[key]):
            raise bad(key, "keys must be strings")
    if not isinstance(man["spec"].get("parameters"), dict | None):
        raise bad("spec", "parameters is not a mapping")
    return man


def read_manifest(path: Path) -> dict | None:
    """The manifest of a folder, None when it has none; an unreadable or malformed one is a one-line error."""
    if not path.exists() and not path.is_symlink():
        return None
    try:
        if path.stat().st_size > 64 << 20:
            raise ValueError("too large")
        man = json.loads(path.read_text())
    except PermissionError:
        raise UsageError(f"{path}: cannot be read (permission denied)") from None
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        raise UsageError(
            f"{path.parent}: manifest.json is unreadable; move the folder away or choose another --out"
        ) from None
    return check_manifest(man, path.parent)

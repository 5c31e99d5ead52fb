"""Reading user files safely and writing ours atomically: the only low-level file code of pdm.

* :func:`read_text` -- a text file, bounded in size before it is read, binary input named as such;
* :func:`load_yaml` / :func:`read_yaml` -- YAML through a strict loader: duplicate keys, too many or too deep
  aliases (a "billion laughs" bomb expands a few hundred bytes to gigabytes), deep nesting and unknown tags are
  one-line :class:`~pdm.ConfigError` s, raised while composing, before anything is expanded;
* :func:`atomic_write` -- write to a temporary file in the same folder, fsync it, rename it into place and fsync
  the folder: readers never see half a file, a ``kill -9`` or a power loss leaves the old file or the new one.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Mapping
from pathlib import Path

import yaml

from ..core.errors import ConfigError, UsageError

__all__ = [
    "MAX_TEXT_BYTES",
    "WriteError",
    "atomic_write",
    "check_regular_file",
    "is_signed",
    "load_yaml",
    "mark_own",
    "mark_temp",
    "own_temp",
    "read_bytes",
    "read_text",
    "read_yaml",
    "sha256_file",
    "temp_name",
]

MARK_XATTR = "user.pdm-sim"  # the tool's own files (pdm.io.outputs.owned_file)
MAX_TEXT_BYTES = 4 << 20  # configs and specs: 4 MiB is far beyond any real one
MAX_YAML_NODES = 200_000  # nodes after alias expansion
MAX_YAML_ALIASES = 1_000
MAX_YAML_DEPTH = 64


def read_text(path: str | Path, field: str, limit: int = MAX_TEXT_BYTES) -> str:
    """The UTF-8 text of a file; a missing file, a folder, a device or pipe (``/dev/null``, a FIFO: never opened,
    so never a hang), one that cannot be read (permission denied), one larger than ``limit`` bytes or a binary
    file is a one-line :class:`ConfigError` on ``field``."""
    path = Path(path)
    data = read_bytes(path, field, limit)
    if b"\0" in data:
        raise ConfigError(field, str(path), "is a binary file, not text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError(field, str(path), "is not UTF-8 text (a binary file?)") from None


def check_regular_file(path: str | Path, field: str) -> os.stat_result:
    """``os.stat`` of a user's input file, or a one-line :class:`ConfigError` saying what it is instead."""
    import stat

    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        why = "is a dangling symbolic link" if path.is_symlink() else "file does not exist"
        raise ConfigError(field, str(path), why) from None
    except OSError as e:
        raise ConfigError(field, str(path), f"cannot be read ({e.strerror or type(e).__name__})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(field, str(path), "is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        kind = "a pipe (FIFO)" if stat.S_ISFIFO(st.st_mode) else "a device or socket"
        raise ConfigError(field, str(path), f"is {kind}, not a regular file")
    return st


def read_bytes(path: str | Path, field: str, limit: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of a user's regular file, bounded by ``limit`` before reading (see :func:`read_text`)."""
    path = Path(path)
    size = check_regular_file(path, field).st_size
    if size > limit:
        raise ConfigError(field, str(path), f"is {size:,d} bytes: larger than the {limit:,d}-byte limit for this file")
    try:
        with open(path, "rb") as fh:
            return fh.read(limit + 1)
    except OSError as e:
        raise ConfigError(field, str(path), f"cannot be read ({e.strerror or type(e).__name__})") from None


# Numbers in YAML files as plain decimals only (YAML 1.2's core schema, keeping PyYAML's rule that a float has a
# dot). PyYAML follows YAML 1.1, where `1_000` is 1000, `1:30` is 90 (base 60) and `0x10` is 16 -- numbers no person
# means by those spellings. Here they stay text, so the one quantity grammar (core.units) refuses them with a hint, as
# it does for `--set`. `.inf` / `.nan` stay text too.
_YAML_INT = re.compile(r"^[-+]?[0-9]+$")
_YAML_FLOAT = re.compile(r"^[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+][0-9]+)?$")  # as PyYAML: a dot
_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader that refuses duplicate keys and bounds aliases, nesting and the expanded size, and reads
    numbers by YAML 1.2's core schema (plain decimals only)."""

    yaml_implicit_resolvers = {  # noqa: RUF012 -- PyYAML's class-level table, replaced (not shared) for this loader
        first: [(tag, rx) for tag, rx in resolvers if tag not in _NUMBER_TAGS]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream, field: str):
        super().__init__(stream)
        self.field = field
        self.n_aliases = 0
        self.n_nodes = 0
        self.depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self.n_aliases += 1
            if self.n_aliases > MAX_YAML_ALIASES:
                raise ConfigError(
                    self.field, f"{self.n_aliases} aliases", f"too many YAML aliases (> {MAX_YAML_ALIASES})"
                )
        else:
            # counted while parsing: a huge flat list is refused after MAX_YAML_NODES nodes, not after all of them
            # (the pure-Python parser takes ~40 us a node)
            self.n_nodes += 1
            if self.n_nodes > MAX_YAML_NODES:
                raise ConfigError(
                    self.field, f"{self.n_nodes:,d}+ nodes", f"YAML expands to more than {MAX_YAML_NODES:,d} nodes"
                )
        self.depth += 1
        try:
            if self.depth > MAX_YAML_DEPTH:
                raise ConfigError(self.field, f"depth {self.depth}", f"YAML nested deeper than {MAX_YAML_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def compose_document(self):
        node = super().compose_document()
        _check_expanded_size(node, self.field)
        return node

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode):
                    key = key_node.value
                    if key in seen:
                        line = key_node.start_mark.line + 1
                        raise ConfigError(self.field, key, f"duplicate key (line {line}): each key may appear once")
                    seen.add(key)
        return super().construct_mapping(node, deep=deep)


_StrictLoader.add_implicit_resolver(_NUMBER_TAGS[0], _YAML_INT, list("-+0123456789"))
_StrictLoader.add_implicit_resolver(_NUMBER_TAGS[1], _YAML_FLOAT, list("-+0123456789."))


def _check_expanded_size(root, field: str):
    """Count the nodes the document expands to (aliases counted at every use, shared sub-trees memoised):
    an alias bomb is refused here, before the constructor builds anything."""
    sizes: dict[int, int] = {}
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if key in sizes and not done:
            continue
        children = []
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [c for kv in node.value for c in kv]
        if done:
            total = 1 + sum(sizes.get(id(c), 1) for c in children)
            sizes[key] = total
            if total > MAX_YAML_NODES:
                raise ConfigError(field, f"{total:,d}+ nodes", f"YAML expands to more than {MAX_YAML_NODES:,d} nodes")
        else:
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in sizes)


def load_yaml(text: str, field: str):
    """Parse YAML text with the strict loader; every problem is a one-line :class:`ConfigError` on ``field``."""
    try:
        loader = _StrictLoader(text, field)  # the reader refuses control characters here, already a YAMLError
    except yaml.YAMLError:
        raise ConfigError(field, "...", "is not valid YAML (it holds control characters: a binary file?)") from None
    try:
        return loader.get_single_data()
    except ConfigError:
        raise
    except yaml.constructor.ConstructorError as e:
        line = getattr(getattr(e, "problem_mark", None), "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        raise ConfigError(
            field, str(e.problem or "a value")[:80], f"is not plain YAML data{where} (tags are not allowed)"
        ) from None
    except yaml.YAMLError as e:
        line = getattr(getattr(e, "problem_mark", None), "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        raise ConfigError(field, "...", f"is not valid YAML{where}") from None
    except RecursionError:
        raise ConfigError(field, "...", f"YAML nested deeper than {MAX_YAML_DEPTH} levels") from None
    except (ValueError, OverflowError):  # PyYAML's scanner: a "\U" escape beyond U+10FFFF (chr() refuses it)
        raise ConfigError(field, "...", "is not valid YAML (an escape names no Unicode character)") from None
    finally:
        loader.dispose()


def read_yaml(path: str | Path, field: str, what: str = "a YAML mapping") -> dict:
    """A YAML file's mapping (``{}`` when empty); any problem -- missing, binary, too large, bad YAML (with its
    line), duplicate keys, alias bombs, a non-mapping -- is a one-line :class:`ConfigError` on ``field``. Shared by
    configs, materials, sweep specs, fit and design specs."""
    text = read_text(path, field)
    try:
        doc = load_yaml(text, field)
    except ConfigError as e:
        raise ConfigError(field, str(path), e.rule if e.field == field else str(e)) from None
    doc = {} if doc is None else doc
    if not isinstance(doc, Mapping):
        raise ConfigError(field, str(path), f"must be {what}")
    return dict(doc)


def temp_name(path: Path) -> Path:
    """The temporary name :func:`atomic_write` uses beside ``path`` (``.NAME.tmp-PID``): the only files the tool
    may remove as leftovers of its own interrupted writes."""
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


TEMP_MARK = b"tmp"  # the MARK_XATTR value of a temporary file while the tool writes it
SIGNATURE = b"sha256:"  # the MARK_XATTR value of a finished file: b"sha256:" + the hex digest of its content
SIGNATURE_SUFFIX = ".pdm-sim-sig"  # beside a file, where the filesystem has no extended attributes


def sha256_file(path: str | Path) -> str:
    """The SHA-256 hex digest of a file's content, read in blocks (any size)."""
    import hashlib

    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def signature_file(path: str | Path) -> Path:
    """Where the signature of ``path`` is kept when its filesystem has no extended attributes
    (``.NAME.pdm-sim-sig`` beside it)."""
    path = Path(path)
    return path.with_name(f".{path.name}{SIGNATURE_SUFFIX}")


def mark_temp(path: Path) -> None:
    """Tag a temporary file the tool has just created (before writing into it), so that a leftover of an
    interrupted write can be told from a user's file of the same name (:func:`own_temp`)."""
    with contextlib.suppress(OSError, AttributeError):
        os.setxattr(path, MARK_XATTR, TEMP_MARK)


def mark_own(path: Path, digest: str | None = None) -> bool:
    """Sign a finished file as the tool's own: the extended attribute ``user.pdm-sim`` holds the SHA-256 of its
    content (``digest``, else read from the file), so any later edit of the content voids the mark. Returns
    False where the filesystem has no extended attributes (then :func:`sign_beside` keeps the signature)."""
    digest = digest or sha256_file(path)
    try:
        os.setxattr(path, MARK_XATTR, SIGNATURE + digest.encode())
        return True
    except (OSError, AttributeError):
        return False


def sign_beside(path: Path, digest: str) -> None:
    """The fallback of :func:`mark_own`: the signature in ``.NAME.pdm-sim-sig`` beside the file (itself written
    atomically, unsigned). Best effort: without it the file is merely not recognised as the tool's own later."""
    with contextlib.suppress(OSError):
        atomic_write(signature_file(path), (SIGNATURE + digest.encode() + b"\n"), fsync=False, mark=False)


def is_signed(path: str | Path) -> bool:
    """True when ``path`` is a file whose content is exactly what the tool wrote there: its signature (extended
    attribute, else the file beside it) matches the SHA-256 of its content. Words in the content count for
    nothing, and an edited file is no longer the tool's own."""
    path = Path(path)
    try:
        if not path.is_file():
            return False
        sig = os.getxattr(path, MARK_XATTR)
    except (OSError, AttributeError):
        sig = None
    if sig is None or not sig.startswith(SIGNATURE):
        try:
            with open(signature_file(path), "rb") as fh:
                sig = fh.read(200).strip()
        except OSError:
            return False
    if not sig.startswith(SIGNATURE):
        return False
    try:
        return sig[len(SIGNATURE) :].decode() == sha256_file(path)
    except (OSError, UnicodeDecodeError):
        return False


def own_temp(path: Path) -> bool:
    """True when ``path`` is a temporary file this tool created (tagged by :func:`mark_temp`). Without extended
    attributes on the filesystem nothing qualifies: a leftover temporary file is then left, never a user's file
    deleted."""
    try:
        return os.getxattr(path, MARK_XATTR) == TEMP_MARK
    except (OSError, AttributeError):
        return False


class WriteError(UsageError):
    """A file the tool could not write (disk full, read-only, permission denied): one line naming the file and
    the reason; what was there before is unchanged (exit 2)."""

    def __init__(self, path: str | Path, err: OSError, what: str = "cannot write"):
        self.path, self.errno = Path(path), err.errno
        reason = err.strerror or type(err).__name__
        super().__init__(f"{path}: {what} ({reason}); nothing of it was kept")


def atomic_write(path: str | Path, data: bytes | str, fsync: bool = True, mark: bool = True) -> str:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, fsync, rename, fsync of the
    folder) and return the SHA-256 of what was written. ``fsync=False`` skips both fsyncs for files that are cheap
    to recompute (still atomic against a killed process). The parent folder must exist. ``mark`` signs the file
    as the tool's own (:func:`mark_own`: see :mod:`pdm.io.outputs`). A symbolic link is written through to the
    file it names (the link stays); a dangling one is refused by :func:`pdm.io.outputs.check_file_target`.

    Any OSError (a full disk, a read-only mount, permission denied) is a one-line :class:`WriteError` naming the
    file; the temporary file is removed, so the old file (or none) stays -- never half a file."""
    import hashlib

    path = Path(path)
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    raw = data if isinstance(data, bytes) else data.encode()
    digest = hashlib.sha256(raw).hexdigest()
    tmp = temp_name(path)
    signed = False
    try:
        with open(tmp, "wb") as fh:
            mark_temp(tmp)
            fh.write(raw)
            if fsync:
                fh.flush()
                os.fsync(fh.fileno())
        if mark:
            signed = mark_own(tmp, digest)
        else:
            with contextlib.suppress(OSError, AttributeError):
                os.removexattr(tmp, MARK_XATTR)
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(e, OSError):
            raise WriteError(path, e) from None
        raise
    if mark and not signed:
        sign_beside(path, digest)
    if fsync:
        with contextlib.suppress(OSError):
            fd = os.open(path.parent, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
    return digest

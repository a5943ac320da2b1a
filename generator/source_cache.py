"""The generated sources of load(), kept per (generator, robot, options) in the gen-rp cache,
so that loading a robot seen before skips SymPy (seconds per robot; the C build is cached
apart, per content, by ffi_build.py).  The key hashes the package's own files: an edited
or upgraded generator never reuses old output.  A robot whose description holds a value
this module cannot spell exactly is generated every time, never guessed."""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from pathlib import Path
from typing import Optional

import sympy as sp

from .description import Robot
from .files import write_files
from .ffi_build import cache_dir, cache_error
from .options import Options
from .pipeline import generate

_SEEN: dict = {}  # (index file, key) -> folder, in this process


@functools.lru_cache(maxsize=1)
def fingerprint() -> str:
    """A hash of every source and template file of the installed package but the checks
    (gen_rp/checks: the oracles, which no product module imports; test_layout.py)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in (".py", ".jinja")
                       and p.relative_to(root).parts[0] != "checks"):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


class _Unspellable(Exception):
    pass


def _spell(v):
    """An exact, canonical text of a description value (floats by repr, sympy by srepr)."""
    if v is None or isinstance(v, (bool, str, int)):
        return repr(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else f"float({str(v)!r})"
    if isinstance(v, sp.Basic):
        return sp.srepr(v)
    if isinstance(v, (tuple, list)):
        return "(" + ",".join(_spell(x) for x in v) + ")"
    if isinstance(v, dict):
        return "{" + ",".join(f"{_spell(k)}:{_spell(v[k])}" for k in sorted(v, key=repr)) + "}"
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return type(v).__name__ + _spell({f.name: getattr(v, f.name) for f in dataclasses.fields(v)})
    raise _Unspellable(type(v).__name__)


def key_of(robot: Robot, options: Options) -> Optional[str]:
    """The cache key of (generator, robot, options), or None if one value has no exact text."""
    try:
        text = _spell(vars(robot)) + _spell(options)
    except _Unspellable:
        return None
    return hashlib.sha256((fingerprint() + "\0" + text).encode()).hexdigest()[:24]


def sources(robot: Robot, options: Options) -> Path:
    """The folder holding the generated files of (robot, options): from the cache when this
    generator made them before, else generated and written there (each file whole)."""
    key = key_of(robot, options)
    index = cache_dir() / "index" / f"{key}.json" if key else None
    if key and (index, key) in _SEEN:
        return _SEEN[index, key]
    if index is not None and index.is_file():
        try:
            entry = json.loads(index.read_text())
            folder = cache_dir() / "src" / entry["dir"]
            if all((folder / name).is_file() for name in entry["files"]):
                _SEEN[index, key] = folder
                return folder
        except (OSError, ValueError, KeyError, TypeError):
            pass  # a damaged entry: generate again
    files = generate(robot, options).files
    digest = hashlib.sha256("".join(files.values()).encode()).hexdigest()[:16]
    folder = cache_dir() / "src" / f"{options.prefix_for(robot)}_{digest}"
    try:
        if not all((folder / name).exists() for name in files):  # each file lands whole (renamed)
            write_files(files, folder)
        if index is not None:
            write_files({index.name: json.dumps({"dir": folder.name, "files": sorted(files)})}, index.parent)
    except OSError as exc:
        raise cache_error(folder, exc) from None
    if key:
        _SEEN[index, key] = folder
    return folder

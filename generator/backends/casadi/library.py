"""P.c and P_casadi.c built into one shared library, and its functions loaded in CasADi."""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Optional

from ...description import Robot
from ...ffi_build import BuildError, cache_dir, cache_error
from ...files import write_files
from ...options import Options
from .wrapper import bridges

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared"]


def build(robot: Robot, options: Optional[Options] = None, *, files: Optional[dict] = None) -> Path:
    """The path of lib<P>_casadi.so for `robot` (options.casadi is implied), built once
    per content into the gen-rp cache (GEN_RP_CACHE); `files` (name -> text) instead of
    generating, e.g. an edited P_casadi.c.  BuildError if it cannot be compiled or written."""
    from ...source_cache import sources

    options = replace(Options.given(options), casadi=True)
    P = options.prefix_for(robot)
    if files is None:  # generated once per (generator, robot, options), as load() does
        files = {f.name: f.read_text() for f in sources(robot, options).iterdir() if f.suffix in (".c", ".h")}
    files = dict(files)
    sources = [f"{P}.c", f"{P}_casadi.c"]
    cc = os.environ.get("CC", "cc")
    key = hashlib.sha256("".join([cc, *CFLAGS, *(files[k] for k in sorted(files))]).encode()).hexdigest()[:16]
    folder = cache_dir() / "casadi" / f"{P}_{key}"
    lib = folder / f"lib{P}_casadi.so"
    if lib.is_file():
        return lib
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{P}_{key}.", dir=folder.parent))
    except OSError as exc:
        raise cache_error(folder, exc) from None
    try:  # built in a private folder, renamed whole: parallel builds never meet
        write_files({k: v for k, v in files.items() if k.endswith((".c", ".h"))}, tmp)
        done = subprocess.run([cc, *CFLAGS, *sources, "-o", lib.name, "-lm"], cwd=tmp,
                              capture_output=True, text=True)
        if done.returncode:
            last = (done.stderr.strip().splitlines() or ["no message"])[-1]
            raise BuildError(f"cannot compile {P}_casadi.c with {cc} ({last[:160]}); set CC to a "
                             "working C compiler")
        try:
            os.rename(tmp, folder)
        except OSError:  # another process finished the same build first
            pass
    except OSError as exc:
        raise BuildError(f"cannot run {cc} ({exc.strerror}); set CC to a working C compiler") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return lib


def load(robot: Robot, options: Optional[Options] = None, *, files: Optional[dict] = None) -> dict:
    """{"forward_dynamics": casadi.Function, "inverse_dynamics", "rk4_step", "tip_pose"}:
    casadi.external over build(robot, options, files=files); with options.casadi_params
    each takes p (Robot.entries() order, bench/casadi_model.py's too) last."""
    import casadi

    options = Options.given(options)
    lib = str(build(robot, options, files=files))
    P = options.prefix_for(robot)
    return {b.kind: casadi.external(b.name, lib) for b in bridges(robot, P, options.casadi_params)}

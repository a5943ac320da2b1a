"""Building generated C as a cffi module: once per content, into a cache shared by every
process (tests under pytest -n, benches, simulate)."""
from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

from .backends.c.cdef import cdef
from .description import Robot
from .options import Options

CFLAGS = ["-std=c99", "-O2"]


def cache_dir() -> Path:
    return Path(os.environ.get("GEN_RP_CACHE", Path.home() / ".cache" / "gen-rp"))


class BuildError(RuntimeError):
    """The generated C could not be built: no working C compiler, or an unwritable cache."""


def cache_error(path, exc: OSError) -> BuildError:
    """The one line for a cache folder that cannot be written."""
    return BuildError(f"cannot write the build cache {path} ({exc.strerror}); "
                      "set GEN_RP_CACHE to a writable folder")


def _one_line(text) -> str:
    lines = [l.strip() for l in str(text).splitlines() if l.strip()]
    return lines[-1] if lines else str(text)


def build(c_dir: Path, robot: Robot, options: Options):
    """Build the module for P.c (and P_sim.c with options.sim) in c_dir, once per
    content, and import it.

    Raises BuildError (one line) if the cache cannot be written or the C not compiled."""
    import cffi

    options = Options.given(options)
    prefix, real, sim = options.prefix_for(robot), options.real, options.sim
    c_dir = Path(c_dir)
    stems = [prefix] + ([f"{prefix}_sim"] if sim else [])
    source = "".join((c_dir / f"{s}.{e}").read_text() for s in stems for e in ("c", "h"))
    key = hashlib.sha256((source + real + " ".join(CFLAGS)).encode()).hexdigest()[:16]
    name = f"_genrp_{prefix}_{key}"
    if name in sys.modules:
        return sys.modules[name]
    out = cache_dir() / "ffi" / name
    lib_files = list(out.glob(f"{name}*.so")) if out.is_dir() else []
    if not lib_files:
        ffi = cffi.FFI()
        ffi.cdef(cdef(robot, options))
        ffi.set_source(name, "".join(f'#include "{s}.h"\n' for s in stems),
                       sources=[str((c_dir / f"{s}.c").resolve()) for s in stems],
                       include_dirs=[str(c_dir.resolve())], extra_compile_args=CFLAGS)
        try:  # compiled in a private folder, the library then renamed into place: parallel
            out.mkdir(parents=True, exist_ok=True)  # builds (pytest -n) never see half a file
            tmp = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=out.parent))
        except OSError as exc:
            raise cache_error(out, exc) from None
        try:
            ffi.compile(tmpdir=str(tmp), verbose=False)
        except (cffi.VerificationError, OSError) as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            cc = os.environ.get("CC", "the default C compiler")
            why = re.search(r"returned non-zero exit status \d+|No such file or directory.*", str(exc))
            raise BuildError(f"cannot compile the generated C with {cc} ("
                             f"{why.group(0) if why else _one_line(exc)[:160]}); set CC to a "
                             "working C compiler") from None
        try:  # the same content gives the same library: a replace by another build is harmless
            for lib in tmp.glob(f"{name}*.so"):
                os.replace(lib, out / lib.name)
        except OSError as exc:
            raise cache_error(out, exc) from None
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        lib_files = list(out.glob(f"{name}*.so"))
        if not lib_files:
            raise BuildError(f"cffi built no library for {name} in {out}")
    spec = importlib.util.spec_from_file_location(name, lib_files[0])
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules[name] = module
    return module

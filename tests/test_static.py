"""The generated C under AddressSanitizer + UBSan, cppcheck and gcc -fanalyzer.

tests/c/sanitize.c drives every generated function (the simulator included) over 1e5
random and extreme states, built with -fsanitize=address,undefined -fno-sanitize-recover
so that any out-of-bounds access or undefined behaviour ends the run. cppcheck and the
analyzer read the generated files; any finding fails. Builds are cached in GEN_RP_CACHE
by content, so a second run only executes them.
"""
import functools
import hashlib
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from gen_rp.description import Robot
from gen_rp.ffi_build import cache_dir
from gen_rp.options import Options
from gen_rp.pipeline import generate
from gen_rp.robot_file import load_robot
from gen_rp.source_cache import sources

ROOT = Path(__file__).resolve().parents[1]
DRIVER = ROOT / "tests" / "c" / "sanitize.c"
FUZZ = ROOT / "tests" / "c" / "fuzz.h"  # included by the driver
SANITIZE = ["-std=c99", "-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
ANALYZE = ["-std=c99", "-O2", "-fanalyzer", "-Wall", "-Wextra", "-Werror", "-c", "-o", os.devnull]
CPPCHECK = ["cppcheck", "--std=c99", "--enable=warning,performance,portability", "--inconclusive",
            "--error-exitcode=1", "--quiet"]
pytestmark = pytest.mark.slow


# (what, robot, real): the seed's chain, a twisted one in double and float, a mixed-joint robot
ROBOTS = {
    "n1-double": (lambda: Robot(1), "double"),
    "n3-twisted-double": (lambda: Robot(3, ("0", "pi/2", "3/4")), "double"),
    "n3-twisted-float": (lambda: Robot(3, ("-pi/3", "0.4", "pi/2")), "float"),
    "mixed-double": (lambda: load_robot(ROOT / "examples" / "mixed.toml"), "double"),
    # 12 coordinates: P_dynamics_batch copies through its table by SSE2, and AVX, transposes
    "n6-twisted-double": (lambda: Robot(6, ("0", "pi/2", "3/4", "0", "-0.4", "0")), "double"),
    "n6-twisted-double-avx": (lambda: Robot(6, ("0", "pi/2", "3/4", "0", "-0.4", "0")), "double"),
}
AVX = os.path.exists("/proc/cpuinfo") and "avx" in open("/proc/cpuinfo").read().split()


def _sources(key):
    """The generated san.h/.c and san_sim.h/.c of one robot, in a folder named by content
    (generated once, in load()'s cache of sources: the sanitizers, cppcheck and the
    analyzer read the same; the -avx build the files of its robot)."""
    return _generated(key.removesuffix("-avx"))


@functools.lru_cache(maxsize=None)
def _generated(key):
    make, real = ROBOTS[key]
    return sources(make(), Options(prefix="san", real=real, sim=True)), real  # load()'s cache


def _run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


@pytest.mark.parametrize("key", list(ROBOTS))
def test_sanitizers_over_extreme_states(key):
    d, real = _sources(key)
    if key.endswith("-avx") and not AVX:
        pytest.skip("no AVX on this CPU")
    # libm per lane: the driver wants the single calls' bits (the kernel: test_sincos.py)
    flags = SANITIZE + ["-Dsan_SINCOS_V_LIBM"] + (["-DSAN_FLOAT"] if real == "float" else []) \
        + (["-mavx"] if key.endswith("-avx") else [])
    driver = DRIVER.read_text() + FUZZ.read_text() + " ".join(flags)
    exe = cache_dir() / "static" / f"{d.name}-sanitize-{hashlib.sha256(driver.encode()).hexdigest()[:12]}"
    exe.parent.mkdir(parents=True, exist_ok=True)  # beside, not in, the cache of sources
    if not exe.exists():
        res = _run(["gcc", *flags, f"-I{d}", str(DRIVER), str(d / "san.c"), str(d / "san_sim.c"),
                    "-lm", "-o", str(exe)])
        assert res.returncode == 0, res.stderr
    res = _run([str(exe), "100000", "2000"], env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1",
                                                      UBSAN_OPTIONS="print_stacktrace=1"))
    assert res.returncode == 0, res.stdout + res.stderr[-3000:]
    assert "100000 states" in res.stdout and "0 failures" in res.stdout, res.stdout


def test_sanitizer_build_catches_an_overflow(tmp_path):
    """The same build with a buffer one element short must fail: the check can fail."""
    make, _ = ROBOTS["n1-double"]
    d = tmp_path / "short"
    d.mkdir()
    for name, text in generate(make(), Options(prefix="san", sim=True)).files.items():
        (d / name).write_text(text)
    driver = DRIVER.read_text().replace("*inertia = exact_alloc(N * N)", "*inertia = exact_alloc(N * N - 1)")
    assert driver != DRIVER.read_text()
    (d / "short.c").write_text(driver)
    exe = d / "short"
    res = _run(["gcc", *SANITIZE, f"-I{d}", f"-I{FUZZ.parent}", str(d / "short.c"), str(d / "san.c"),
                str(d / "san_sim.c"), "-lm", "-o", str(exe)])
    assert res.returncode == 0, res.stderr
    res = _run([str(exe), "10", "0"])
    assert res.returncode != 0 and "heap-buffer-overflow" in res.stderr


@pytest.mark.parametrize("key", [k for k in ROBOTS if not k.startswith("n6")])  # for the sanitizers
def test_cppcheck_finds_nothing(key):
    if shutil.which("cppcheck") is None:
        pytest.fail("cppcheck is not installed: `make deps` installs it")
    d, _ = _sources(key)
    # cppcheck's own incremental analysis (--cppcheck-build-dir): it reanalyses a file whose
    # content, included headers or options changed and replays its findings for one that did
    # not; d is named by its content, so a new generator's C is always analysed afresh
    tool = _run(["cppcheck", "--version"]).stdout + " ".join(CPPCHECK)  # what cppcheck's own hash may leave out
    build = cache_dir() / "static" / f"cppcheck-{d.name}-{hashlib.sha256(tool.encode()).hexdigest()[:10]}"
    build.mkdir(parents=True, exist_ok=True)
    res = _run([*CPPCHECK, f"--cppcheck-build-dir={build}", f"-I{d}", str(d / "san.c"), str(d / "san_sim.c")])
    assert res.returncode == 0 and not res.stderr.strip(), res.stderr


def test_cppcheck_build_dir_replays_its_findings(tmp_path):
    """The check can fail with its build dir warm: a finding is reported on the second run
    of an unchanged file too, as on the first."""
    if shutil.which("cppcheck") is None:
        pytest.fail("cppcheck is not installed: `make deps` installs it")
    (tmp_path / "bad.c").write_text("int f(void) { int a[3] = {0, 1, 2}; return a[5]; }\n")
    for _ in range(2):
        res = _run([*CPPCHECK, f"--cppcheck-build-dir={tmp_path}", str(tmp_path / "bad.c")])
        assert res.returncode == 1 and "arrayIndexOutOfBounds" in res.stderr, res.stderr


@pytest.mark.parametrize("key", [k for k in ROBOTS if not k.startswith("n6")])  # for the sanitizers
def test_gcc_analyzer_finds_nothing(key):
    d, _ = _sources(key)
    for src in ("san.c", "san_sim.c"):
        res = _run(["gcc", *ANALYZE, f"-I{d}", str(d / src)])
        assert res.returncode == 0 and not res.stderr.strip(), res.stderr

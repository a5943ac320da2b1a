"""Instructions per call of every timed function, counted by callgrind: a figure the load on
a shared machine does not move, and the share of it spent in libm (sine and cosine).

The drivers' "count REPS" mode (bench/c/timing.h) runs each call REPS times with callgrind's
instrumentation on and dumps one profile per label; this module runs a driver so and reads
the dumps: Ir per call, and the Ir of libm's own code (sin, cos, sincos) per call.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

REPS = 256


def available() -> bool:
    return shutil.which("valgrind") is not None and Path("/usr/include/valgrind/callgrind.h").exists()


def parse_dump(text: str) -> tuple:
    """(label, total Ir, Ir in libm) of one callgrind dump (format version 1, events Ir)."""
    label = re.search(r"^desc: Trigger: Client Request: (.*)$", text, re.M)
    totals = re.search(r"^totals: (\d+)", text, re.M)
    names, ob, skip, libm = {}, "", False, 0
    for line in text.splitlines():
        if skip:           # the inclusive cost of a call, not the caller's own
            skip = False
            continue
        if line.startswith(("ob=", "cob=")):
            m = re.match(r"c?ob=(?:\((\d+)\))?\s*(.*)", line)
            ref, name = m.groups()
            if ref and name:
                names[ref] = name
            if line.startswith("ob="):
                ob = names.get(ref, name) if ref else name
        elif line.startswith("calls="):
            skip = True
        elif line and (line[0].isdigit() or line[0] in "+-*"):
            if "/libm." in ob or ob.endswith("libm.so.6"):
                libm += int(line.split()[-1])
    return (label.group(1) if label else None, int(totals.group(1)) if totals else 0, libm)


def count(cmd: list, reps: int = REPS) -> dict:
    """label -> dict(ir=instructions per call, libm=of which in libm) for a driver command
    (executable and its input files, without the mode)."""
    with tempfile.TemporaryDirectory(prefix="bench-cg-") as tmp:
        out = Path(tmp) / "cg.out"
        proc = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no",
                               f"--callgrind-out-file={out}", *[str(c) for c in cmd], "count", str(reps)],
                              capture_output=True, text=True, cwd=tmp)
        if proc.returncode:
            raise RuntimeError(f"callgrind failed: {proc.stderr.strip().splitlines()[-1:]}")
        res = {}
        for dump in sorted(Path(tmp).glob("cg.out.*"), key=lambda p: int(p.suffix[1:])):
            label, total, libm = parse_dump(dump.read_text())
            if label:
                res[label] = dict(ir=total / reps, libm=libm / reps)
        return res

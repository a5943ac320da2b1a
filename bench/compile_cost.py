"""The compile cost of one large robot's C: generation seconds, then gcc -std=c99 -O2 -c of
rp<n>.c under wait4 (wall and CPU seconds, peak resident MB, object KiB).

    python bench/compile_cost.py --links 40 [--without NAMES] [--batch-route auto|vector|loop]

--without leaves functions out of the default set (all of them), e.g.
`--without inverse_dynamics_derivatives,forward_dynamics_derivatives,rk4_step` for issue 19's
"rp40 with every function" of before the derivatives.  The object is cached per source text
in build/bench (harness.compile_object): a second run prints the first measurement, marked
cached.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import BUILD, CFLAGS, _write_if_changed, compile_object  # noqa: E402
from gen_rp.description import Robot  # noqa: E402
from gen_rp.options import BATCH_ROUTES, FUNCTIONS, Options  # noqa: E402
from gen_rp.pipeline import generate  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench/compile_cost.py", description=__doc__.splitlines()[0])
    ap.add_argument("--links", type=int, required=True)
    ap.add_argument("--without", default="", help="comma-separated functions to leave out")
    ap.add_argument("--batch-route", choices=BATCH_ROUTES, default="auto")
    args = ap.parse_args(argv)
    without = [f for f in args.without.split(",") if f]
    unknown = [f for f in without if f not in FUNCTIONS]
    if unknown:
        ap.error(f"unknown function(s): {', '.join(unknown)}")
    options = Options(functions=tuple(f for f in FUNCTIONS if f not in without), batch_route=args.batch_route)
    robot = Robot(args.links)
    t0 = time.perf_counter()
    g = generate(robot, options)
    gen_s = time.perf_counter() - t0
    tag = "-".join(["cost", args.batch_route] + sorted(without))
    src = BUILD / "robots" / robot.name / f"src-{hashlib.sha256(tag.encode()).hexdigest()[:10]}"
    _write_if_changed(g.files, src)
    c = compile_object(src / f"{robot.name}.c", CFLAGS, f"{robot.name}-cost", deps=[src / f"{robot.name}.h"])
    cpu = os.cpu_count()
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"rp{args.links}, {len(options.wanted())} functions"
          f"{' (without ' + ', '.join(without) + ')' if without else ''}, batch route {args.batch_route}: "
          f"generation {gen_s:.1f} s; gcc {' '.join(CFLAGS)} -c: {c.seconds:.1f} s wall, "
          f"{c.cpu or float('nan'):.1f} s CPU, {c.peak_mb:.0f} MB peak, object {c.size / 1024:.0f} KiB"
          f"{' (cached: the first measurement)' if c.cached else ''}; {cpu} cores, load {load}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

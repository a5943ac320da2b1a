"""The generated C on Cortex-M under QEMU, compared with the host's double build.

    python embedded/run.py [--out build/embedded] [--docs docs/embedded.md | --no-docs]
                                                            (make embedded)

For each robot (the seed's rp3, a twisted chain, a spatial robot file) and each target
(Cortex-M4F in float, hard float fpv4-sp-d16, on mps2-an386; Cortex-M3 in double, soft float,
on mps2-an385), at -Os and -O2: the pipeline writes the C (as the gen-rp CLI does), arm-none-eabi-gcc compiles it
with the project's strict flags, it is linked with the firmware of this folder (for rp3 also
the task-space example task_space.c) and run under qemu-system-arm; every value the firmware
prints (as the bits of the number) is compared with the host's double build of the same
robot (gen_rp.ffi).  Prints sizes, stack, undefined symbols, errors, instructions per call,
and what float costs over many random states; when every check passes, writes the measured
block of docs/embedded.md (between its markers).  Exit status 1 if a tolerance, the symbol
rule or a goal fails; 2 if the toolchain is missing.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the emb_* modules beside this file

import emb_host  # noqa: E402
import emb_report  # noqa: E402
from emb_goals import (CONTROLLER, DERIVATIVES, GOAL_FLOAT_REL, GOAL_FRAME_BYTES, GOAL_TEXT_BYTES,  # noqa: E402,F401
                       GOAL_TS_SHRINK, check, controller_text, worst_frame)
from emb_host import SIM_CHUNK, TS_CHUNK, TS_CHUNKS, tip_errors  # noqa: E402,F401
from emb_toolchain import (Failed, Missing, TASK_SPACE_PREFIX, build, check_tools,  # noqa: E402,F401
                           forbidden, run, run_qemu, sizes, stack_usage, symbols, undefined)

OPTS = ("-Os", "-O2")


@dataclass(frozen=True)
class Target:
    name: str
    real: str
    cpu: tuple
    machine: str
    tol: float  # relative to the largest magnitude of each result


TARGETS = (
    Target("m4f", "float", ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"),
           "mps2-an386", 1e-4),
    Target("m3", "double", ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"), "mps2-an385", 1e-12),
)
# name -> gen-rp arguments (--links N [--alpha ..] or --robot FILE, and --prefix)
ROBOTS = {"rp3": ("--links", "3", "--prefix", "rp3"),
          "tw3": ("--links", "3", "--alpha", "0,pi/2,-pi/2", "--prefix", "tw3"),
          "spatial4": ("--robot", str(HERE.parent / "examples" / "spatial.toml"), "--prefix", "spatial4")}


def generate(name, real):
    """The folder of what `gen-rp <ROBOTS[name]> --real <real> --sim` writes: the same
    pipeline's files, from load()'s cache of sources (generated once per generator, robot
    and options; the CLI's own files are tested in tests/test_cli.py)."""
    from gen_rp.options import Options
    from gen_rp.source_cache import sources

    desc, prefix = robot_of(ROBOTS[name])
    args = [Path(a).name if a.endswith(".toml") else a for a in ROBOTS[name]]
    return sources(desc, Options(prefix=prefix, real=real, sim=True,
                                 command=" ".join(["gen-rp", *args, "--real", real, "--sim"])))


def robot_of(args):
    """The description that gen-rp builds from these arguments, and the prefix."""
    from gen_rp.description import Robot
    from gen_rp.robot_file import load_robot

    opt = dict(zip(args[::2], args[1::2]))
    if "--robot" in opt:
        robot = load_robot(Path(opt["--robot"]))
    else:
        alpha = tuple(a.strip() for a in opt["--alpha"].split(",")) if "--alpha" in opt else None
        robot = Robot(int(opt["--links"]), alpha)
    return robot, opt.get("--prefix", robot.name)


def run_all(out, robots=tuple(ROBOTS), log=print):
    from gen_rp.ffi import load
    from gen_rp.options import Options

    check_tools()
    out = Path(out)
    results = {}
    hosts = {}
    for robot in robots:
        desc, prefix = robot_of(ROBOTS[robot])
        src = {t.real: generate(robot, t.real) for t in TARGETS}
        host = load(desc, Options(prefix=prefix, sim=True), out_dir=src["double"])
        hosts[robot] = (host, src, prefix, desc)
        cases = emb_host.fixed_cases(desc)
        ref = emb_host.host_reference(host, cases, task_space=prefix == TASK_SPACE_PREFIX)
        hook = f"{prefix}_SINCOS" in (src["float"] / f"{prefix}.c").read_text()
        variants = [(t, opt, False) for t in TARGETS for opt in OPTS]
        if hook and robot == "rp3":
            variants.append((TARGETS[0], "-Os", True))
        for target, opt, with_hook in variants:
            name = f"{robot} {target.name} {target.real} {opt}" + (" +sincos hook" if with_hook else "")
            bdir = out / "build" / name.replace(" ", "_").replace("+", "")
            bdir.mkdir(parents=True, exist_ok=True)
            (bdir / "cases.h").write_text(emb_host.cases_h(cases, target.real))
            objs, stacked, elf = build(src[target.real], prefix, target, opt, bdir, hook=with_hook)
            got = emb_host.parse(run_qemu(target, elf), target.real)
            per_call, per_tick = emb_host.instructions(got)
            und = undefined(objs)
            elf_syms = symbols(elf)
            results[name] = dict(
                robot=robot, target=target, opt=opt, hook=with_hook, prefix=prefix,
                all_rp=desc.ndof == 2 * desc.n, sim_steps=cases["chunks"] * SIM_CHUNK,
                files={o.name: sizes(o) for o in stacked}, undefined=und,
                forbidden=forbidden(und) if target.real == "float" else [],
                elf_double_helpers=sorted(s for s in elf_syms if s.startswith("__aeabi_d"))
                if target.real == "float" else [],
                stack=stack_usage(stacked), measured_stack=got["stack"], instructions=per_call,
                instr_per_tick=per_tick, errors=emb_host.compare(got, ref), tol=target.tol,
                kinematics=sorted(got["kin"]), tip_errors=tip_errors(got["ts"]) if got["ts"] else None,
                host_tip_errors=[float(v) for v in (ref["ts"][:, :3] ** 2).sum(axis=1) ** 0.5]
                if got["ts"] else None)
            log(f"  ran {name}")
    host, src, prefix, desc = hosts["rp3"]
    results["float cost"] = emb_host.float_cost(
        host, load(desc, Options(prefix=prefix, real="float"), out_dir=src["float"]))
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="embedded/run.py", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/embedded"))
    ap.add_argument("--docs", type=Path, default=HERE.parent / "docs" / "embedded.md",
                    help="the page whose measured block to rewrite when every check passes")
    ap.add_argument("--no-docs", action="store_true", help="write no docs")
    args = ap.parse_args(argv)
    if not args.no_docs:  # a page without its markers is refused before the builds
        try:
            emb_report.split_docs(args.docs.read_text())
        except (OSError, ValueError) as exc:
            print(f"embedded: {args.docs}: {getattr(exc, 'strerror', None) or exc}", file=sys.stderr)
            return 2
    try:
        results = run_all(args.out)
    except Missing as exc:
        print(f"embedded: {exc}", file=sys.stderr)
        return 2
    except Failed as exc:
        print(f"embedded: failed: {exc}", file=sys.stderr)
        return 1
    print(emb_report.table(results))
    bad = check(results)
    for b in bad:
        print(f"FAIL {b}")
    if not bad and not args.no_docs:
        emb_report.write_docs(args.docs, results)
        print(f"embedded: wrote the measured block of {args.docs}")
    print("embedded: all checks passed" if not bad else f"embedded: {len(bad)} checks failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

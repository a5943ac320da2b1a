"""The runs of `gen-rp simulate --batch FILE.csv`: one run per row of a CSV file.

The header names the columns; every column is optional:
  run                 a label per run (letters, digits, _ . + -; unique), default 1, 2, ...
  q1.., l1..          the start Theta, by the coordinate names of the output CSV
  dq1.., dl1..        the start rates
  L1, mu1, J1xx..     the robot's numbers by the symbols of P_params (params.PARAMETERS:
  J1zz, gx, gy, gz,   J by its upper triangle, gravity g, tip masses mt with payloads)
  mt1..
A number not in the file is the command's (--theta0, --dtheta0, --L, ... or their
defaults).  Each row's numbers go through the one validation (params.check_params, the
stops through stops.check_stops, the start inside its stops) before anything runs; any
problem is one DescriptionError naming the file, the line and the column.  Blank lines
and lines starting with # are skipped.
"""
from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..description import DescriptionError, Robot
from ..params import Params, check_numbers, check_params
from ..stops import check_stops

MAX_RUNS = 100_000
MAX_BYTES = 64 << 20
LABEL = re.compile(r"[A-Za-z0-9_+\-][A-Za-z0-9_.+\-]{0,63}")


@dataclass
class Run:
    label: str
    line: int             # the file's line of the row
    robot: Robot          # with the row's numbers
    x0: np.ndarray        # (2N,)
    lower: np.ndarray     # its stops (N,), after the row's L
    upper: np.ndarray


def parameter_columns(robot: Robot) -> dict:
    """column name -> (Param, link or None, index) for every number of the robot's P_params."""
    out = {}
    for prm in robot.param_table:
        for link in (range(robot.n) if prm.per_link else [None]):
            for idx in prm.indices():
                out[prm.symbol_name(link, idx)] = (prm, link, idx)
    return out


def _lines(path: Path):
    """(line number, text) of the lines that hold a row: no blank lines, no # comments."""
    try:
        if path.stat().st_size > MAX_BYTES:
            raise DescriptionError(f"{path}: larger than {MAX_BYTES >> 20} MiB")
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise DescriptionError(f"--batch {path}: cannot read it ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise DescriptionError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    for k, line in enumerate(text.splitlines(), 1):
        if line.strip() and not line.lstrip().startswith("#"):
            yield k, line


def _header(path, line, cells, coords, params):
    seen = {}
    for col, name in enumerate(cells, 1):
        if name == "":
            raise DescriptionError(f"{path}: line {line} (the header), column {col}: no name")
        if name in seen:
            raise DescriptionError(f"{path}: line {line} (the header), column {col}: {name!r} "
                                   f"again (first in column {seen[name]})")
        if name != "run" and name not in coords and name not in params:
            hint = " (a tip mass needs a robot with payloads)" if name.startswith("mt") else ""
            raise DescriptionError(
                f"{path}: line {line} (the header), column {col}: unknown name {name!r}{hint}; "
                f"expected run, the coordinates {_span(list(coords))}, or the numbers "
                f"{_span(list(params))}")
        seen[name] = col


def _span(names) -> str:
    return ",".join(names) if len(names) <= 8 else ",".join(names[:4]) + ",..," + ",".join(names[-2:])


def _number(path, line, name, text) -> float:
    where = f"{path}: line {line}, column {name}"
    if text == "":
        raise DescriptionError(f"{where}: empty (leave the column out to use the command's value)")
    try:
        v = float(text)
    except ValueError:
        raise DescriptionError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise DescriptionError(f"{where}: must be a finite number, got {text!r}")
    return v


def read_runs(path: Path, robot: Robot, x0, real: str = "double") -> list:
    """The runs of a batch file over `robot` (the command's, its numbers and stops) and
    the command's start x0 (2N,): a list of Run, every row checked (module docstring)."""
    path = Path(path)
    coords = {c.name: c.index for c in robot.coords}
    coords.update({f"d{c.name}": robot.ndof + c.index for c in robot.coords})
    params = parameter_columns(robot)
    rows = list(_lines(path))
    if not rows:
        raise DescriptionError(f"{path}: empty; the first line names the columns (run, q1, ..)")
    parsed = list(csv.reader([text for _, text in rows], skipinitialspace=True))
    (head_line, _), header = rows[0], [c.strip() for c in parsed[0]]
    _header(path, head_line, header, coords, params)
    if len(rows) == 1:
        raise DescriptionError(f"{path}: no runs, only the header (one row per run)")
    if len(rows) - 1 > MAX_RUNS:
        raise DescriptionError(f"{path}: {len(rows) - 1} runs, more than {MAX_RUNS}")
    runs, labels = [], {}
    for k, ((line, _), cells) in enumerate(zip(rows[1:], parsed[1:]), 1):
        cells = [c.strip() for c in cells]
        if len(cells) != len(header):
            raise DescriptionError(f"{path}: line {line}: {len(cells)} values, the header names "
                                   f"{len(header)}")
        row = dict(zip(header, cells))
        label = row.get("run", str(k))
        if not LABEL.fullmatch(label):
            raise DescriptionError(f"{path}: line {line}, column run: {label!r} is not a run label "
                                   "(1 to 64 letters, digits, _ . + -, not starting with .)")
        if label in labels:
            raise DescriptionError(f"{path}: line {line}, column run: {label!r} again (first on "
                                   f"line {labels[label]})")
        labels[label] = line
        values = {name: _number(path, line, name, text) for name, text in row.items() if name != "run"}
        runs.append(_run(path, line, label, robot, np.array(x0, float), values, coords, params, real))
    return runs


def _run(path, line, label, robot, x0, values, coords, params, real) -> Run:
    where = f"{path}: line {line}"
    changed = {name: v for name, v in values.items() if name in params}
    if changed:
        robot = _with_numbers(robot, changed, params, real, where)
    for name, v in values.items():
        if name in coords:
            x0[coords[name]] = v
    try:
        check_numbers(robot, real)
        lower, upper = check_stops(robot)  # the extension stops follow the row's L
    except DescriptionError as exc:
        raise DescriptionError(f"{where}: {exc}" + (" (with its columns "
                               f"{','.join(changed)})" if changed else "")) from None
    for c in robot.coords:
        v, lo, hi = x0[c.index], lower[c.index], upper[c.index]
        if not lo <= v <= hi:
            whose = "" if c.name in values else " (the command's)"
            raise DescriptionError(f"{where}, column {c.name}: {v:g}{whose} outside its stops "
                                   f"[{lo:g}, {hi:g}]")
    return Run(label, line, robot, x0, lower, upper)


def _with_numbers(robot, changed, params, real, where) -> Robot:
    """The robot with a row's numbers, checked by params.check_params first."""
    p = Params.from_robot(robot)
    for name, v in changed.items():
        prm, link, idx = params[name]
        a = getattr(p, prm.name)
        a[(() if link is None else (link,)) + idx] = v
        if prm.shape == (3, 3):  # J is symmetric: the column sets both entries
            a[(link,) + idx[::-1]] = v
    check_params(p, robot, real=real, where=f"column:{where}")
    try:
        links = []
        for i, link in enumerate(robot.links):
            fields = {prm.name: (getattr(p, prm.name)[i].tolist() if prm.shape else float(getattr(p, prm.name)[i]))
                      for prm in robot.param_table if prm.per_link}
            try:
                links.append(replace(link, **fields))
            except DescriptionError as exc:
                raise DescriptionError(f"link {i + 1}: {exc}") from None
        return Robot(links=links, gravity=tuple(p.gravity), name=robot.name, source=robot.source,
                     payload=robot.payload)
    except DescriptionError as exc:
        raise DescriptionError(f"{where}: {exc}") from None


"""Robot files: a TOML description of an arm (README, docs/model.md), read into a Robot.

    name = "arm3"                  # C prefix
    gravity = [0.0, 0.0, -9.81]    # base frame, m/s^2
    [[link]]
    joint = "RP"                   # "RP" (default), "R" or "P"
    twist = "pi/2"                 # alpha_i, rad
    L = 1.0                        # m
    mu = 2.0                       # kg/m
    J = [[8e-4, 0, 0], [0, 8e-4, 0], [0, 0, 8e-4]]
    tip_mass = 0.5                 # kg at O_{i+1}

Every problem is one DescriptionError naming the file, the link and the key: the keys
and their types here, the rules of the numbers in params.py (the same for simulate's
options and the Python API), their fit to --real by params.check_numbers when code is
generated.  A massless rod (mu = 0) is a valid link: I(Theta) is checked where it is used.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

from .description import MAX_LINKS, DescriptionError, Link, Robot
from .stops import check_stops

TOP_KEYS = {"name": "the C prefix", "gravity": "gravity vector, m/s^2", "link": "the links, in order"}
LINK_KEYS = {"joint", "twist", "L", "mu", "J", "tip_mass", "angle", "extension",
             "angle_stops", "extension_stops"}
_NUMBER_KEYS = ("L", "mu", "tip_mass", "extension")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_link(where: str, raw: dict) -> dict:
    unknown = sorted(set(raw) - LINK_KEYS)
    if unknown:
        raise DescriptionError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(LINK_KEYS))})")
    for key in ("L", "mu"):
        if key not in raw:
            raise DescriptionError(f"{where}: missing key {key!r}")
    for key in _NUMBER_KEYS:
        if key in raw and (not _is_number(raw[key]) or not math.isfinite(raw[key])):
            raise DescriptionError(f"{where}: key {key!r} must be a finite number, got {raw[key]!r}")
    if "joint" in raw and not isinstance(raw["joint"], str):
        raise DescriptionError(f"{where}: key 'joint' must be \"RP\", \"R\" or \"P\", got {raw['joint']!r}")
    for key in ("twist", "angle"):
        if key in raw and not (isinstance(raw[key], str) or _is_number(raw[key])):
            raise DescriptionError(f"{where}: key {key!r} must be a number or text such as \"pi/2\"")
    if "J" in raw:
        J = raw["J"]
        ok = (_is_number(J) or (isinstance(J, list) and len(J) == 6 and all(map(_is_number, J)))
              or (isinstance(J, list) and len(J) == 3 and all(
                  isinstance(r, list) and len(r) == 3 and all(map(_is_number, r)) for r in J)))
        if not ok:
            raise DescriptionError(f"{where}: key 'J' must be a number, 6 numbers "
                                   "(xx, xy, xz, yy, yz, zz) or a 3x3 matrix")
    for key in ("angle_stops", "extension_stops"):
        if key in raw:
            v = raw[key]
            if not (isinstance(v, list) and len(v) == 2 and all(map(_is_number, v))):
                raise DescriptionError(f"{where}: key {key!r} must be [lower, upper]")
    return dict(raw)


def load_robot(path) -> Robot:
    """Read and check a robot file; raises DescriptionError with a one-line message."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise DescriptionError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise DescriptionError(f"{path}: not a UTF-8 text file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DescriptionError(f"{path}: not valid TOML: {exc}") from None
    return robot_from_dict(data, str(path))


def robot_from_dict(data: dict, where: str = "robot") -> Robot:
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise DescriptionError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(TOP_KEYS)})")
    from .options import check_prefix

    name = data.get("name", Path(where).stem)
    if not isinstance(name, str):
        raise DescriptionError(f"{where}: key 'name' must be text, got {name!r}")
    try:
        check_prefix(name)
    except ValueError as exc:
        raise DescriptionError(f"{where}: key 'name': {exc}") from None
    gravity = data.get("gravity", [0.0, 0.0, -9.81])
    if not (isinstance(gravity, list) and len(gravity) == 3 and all(map(_is_number, gravity))
            and all(math.isfinite(g) for g in gravity)):
        raise DescriptionError(f"{where}: key 'gravity' must be 3 finite numbers")
    raw_links = data.get("link")
    if raw_links is None or raw_links == []:
        raise DescriptionError(f"{where}: no [[link]] tables: a robot needs at least one link")
    if not isinstance(raw_links, list) or not all(isinstance(x, dict) for x in raw_links):
        raise DescriptionError(f"{where}: 'link' must be an array of tables ([[link]])")
    if len(raw_links) > MAX_LINKS:
        raise DescriptionError(f"{where}: {len(raw_links)} links, at most {MAX_LINKS} are supported")
    links = []
    for k, raw in enumerate(raw_links, start=1):
        at = f"{where}: link {k}"
        fields = _check_link(at, raw)
        fields.setdefault("J", 0.0)
        try:
            links.append(Link(**fields))
        except DescriptionError as exc:
            raise DescriptionError(f"{at}: {exc}") from None
    payload = any("tip_mass" in raw for raw in raw_links)
    robot = Robot(links=links, gravity=gravity, name=name, source=where, payload=payload)
    try:  # stops that disagree with the model (stops.py: the rule the simulator applies)
        check_stops(robot)
    except DescriptionError as exc:
        raise DescriptionError(f"{where}: {exc}") from None
    return robot

"""load()'s cache of generated sources (source_cache.py): a hit gives the very files the
pipeline writes, and every input that changes the output changes the key."""
import json
import subprocess
import sys

import pytest
import sympy as sp

from gen_rp import source_cache
from gen_rp.description import Link, Robot
from gen_rp.ffi import load
from gen_rp.options import Options
from gen_rp.pipeline import generate

SMALL = Options(functions=("forward_dynamics",))


def test_a_hit_holds_the_files_the_pipeline_writes(tmp_path, monkeypatch):
    monkeypatch.setenv("GEN_RP_CACHE", str(tmp_path))
    robot = Robot(2, (0, "pi/3"))
    folder = source_cache.sources(robot, SMALL)
    files = generate(robot, SMALL).files
    assert sorted(p.name for p in folder.iterdir()) == sorted(files)
    assert all((folder / name).read_text() == text for name, text in files.items())
    assert source_cache.sources(robot, SMALL) == folder


def test_a_new_process_skips_the_generation(tmp_path):
    """The second process finds the index and never calls the pipeline's generate."""
    code = ("import sys, gen_rp.source_cache as c\n"
            "from gen_rp.description import Robot\nfrom gen_rp.options import Options\n"
            "if sys.argv[1] == 'hit':\n"
            "    c.generate = lambda *a, **k: sys.exit('generated again')\n"
            "print(c.sources(Robot(1), Options(functions=('forward_dynamics',))))\n")
    env = {"GEN_RP_CACHE": str(tmp_path), "PATH": "/usr/bin:/bin"}
    first = subprocess.run([sys.executable, "-c", code, "miss"], env=env, capture_output=True, text=True)
    second = subprocess.run([sys.executable, "-c", code, "hit"], env=env, capture_output=True, text=True)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert first.stdout == second.stdout


def test_a_damaged_index_entry_generates_again(tmp_path, monkeypatch):
    monkeypatch.setenv("GEN_RP_CACHE", str(tmp_path))
    monkeypatch.setattr(source_cache, "_SEEN", {})
    robot = Robot(1)
    folder = source_cache.sources(robot, SMALL)
    (index,) = (tmp_path / "index").iterdir()
    real = source_cache.generate
    for damage in ("{not json", json.dumps({"dir": folder.name, "files": ["missing.c"]})):
        index.write_text(damage)
        monkeypatch.setattr(source_cache, "_SEEN", {})
        calls = []
        monkeypatch.setattr(source_cache, "generate", lambda *a: calls.append(1) or real(*a))
        assert source_cache.sources(robot, SMALL) == folder
        assert calls == [1]


def _variants():
    base = dict(joint="RP", twist=0.3, L=0.5, mu=0.8, J=(0.01, 0, 0, 0.02, 0, 0.03), tip_mass=0.1)
    yield Robot(links=[Link(**base)], payload=True)
    yield Robot(links=[Link(**dict(base, twist=0.30000000000000004))], payload=True)  # one ulp
    yield Robot(links=[Link(**dict(base, twist="pi/2"))], payload=True)
    yield Robot(links=[Link(**dict(base, L=0.5000000000000001))], payload=True)
    yield Robot(links=[Link(**dict(base, J=(0.01, 1e-4, 0, 0.02, 0, 0.03)))], payload=True)
    yield Robot(links=[Link(**dict(base, tip_mass=0.2))], payload=True)
    yield Robot(links=[Link(**dict(base, extension_stops=(0.1, 0.4)))], payload=True)
    yield Robot(links=[Link(**dict(base, angle_stops=(-1, 1)))], payload=True)
    yield Robot(links=[Link(**dict(base, joint="R", extension=0.2))], payload=True)
    yield Robot(links=[Link(**dict(base, joint="P", angle=0.1))], payload=True)
    yield Robot(links=[Link(**base)], payload=True, gravity=(0, 0, -9.81))
    yield Robot(links=[Link(**base)], payload=True, name="arm")
    yield Robot(links=[Link(**base)], payload=True, source="arm.toml")
    yield Robot(links=[Link(**dict(base, tip_mass=0.0))], payload=True)
    yield Robot(links=[Link(**dict(base, tip_mass=0.0))], payload=False)


def test_every_description_value_changes_the_key():
    keys = [source_cache.key_of(r, Options()) for r in _variants()]
    assert None not in keys and len(set(keys)) == len(keys)
    assert source_cache.key_of(next(_variants()), Options()) == keys[0]  # and only they do


@pytest.mark.parametrize("change", [dict(real="float"), dict(bake=True), dict(sim=True), dict(prefix="arm"),
                                    dict(functions=("mass_matrix",)), dict(casadi=True), dict(command="x")])
def test_every_option_changes_the_key(change):
    from dataclasses import replace
    robot = Robot(2)
    assert source_cache.key_of(robot, replace(Options(), **change)) != source_cache.key_of(robot, Options())


def test_an_edited_generator_changes_the_key(monkeypatch):
    robot = Robot(2)
    before = source_cache.key_of(robot, Options())
    monkeypatch.setattr(source_cache, "fingerprint", lambda: "another generator")
    assert source_cache.key_of(robot, Options()) != before


def test_a_value_without_exact_text_is_not_cached(tmp_path, monkeypatch):
    """A description value the key cannot spell: generated every time, never guessed."""
    monkeypatch.setenv("GEN_RP_CACHE", str(tmp_path))
    robot = Robot(1)
    robot.extra = object()
    assert source_cache.key_of(robot, SMALL) is None
    model = load(robot, SMALL)
    assert model.forward_dynamics is not None and not (tmp_path / "index").exists()


def test_sympy_values_are_spelled_exactly():
    assert source_cache._spell(sp.Float("0.1", 30)) != source_cache._spell(sp.Float("0.1", 53))
    assert source_cache._spell(sp.pi / 2) == sp.srepr(sp.pi / 2)


@pytest.mark.slow
def test_keys_over_many_random_robots():
    """2000 random robots (every joint kind, twists, J, payloads, gravity): the key of a
    robot built twice from the same numbers is the same, and no two robots share one."""
    import numpy as np

    from conftest import random_robot

    keys = set()
    for seed in range(2000):
        n = 1 + seed % 5
        robot, again = (random_robot(np.random.default_rng(seed), n) for _ in range(2))
        key = source_cache.key_of(robot, SMALL)
        assert key == source_cache.key_of(again, SMALL) and key is not None
        keys.add(key)
    assert len(keys) == 2000

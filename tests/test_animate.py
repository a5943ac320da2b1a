"""gen-rp simulate --animate (issue 16): the seed's example in one command, the drawing
against the model (O_{i+1} = O_i + l_i x_i, the rods' extents, the tip), 2-D or 3-D, held
links in red, the contacts found step by step, frames decimated to --fps, bad input (one
line, exit 2, nothing written) and a late failure (nothing replaced)."""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from gen_rp import simulate
from gen_rp.description import Robot
from gen_rp.robot_file import load_robot
from gen_rp.simulate import animate, derived, engine
from gen_rp.stops import check_stops

ROOT = Path(__file__).resolve().parents[1]
GEN_RP = Path(sys.executable).parent / "gen-rp"
SEED_X0 = np.r_[0, 0, np.pi / 2, 0.4, 0.25, 0.25, np.zeros(6)]
OLD = b"old\n"


def _frames(path):
    im = Image.open(path)
    return [f.convert("RGB") for f in ImageSequence.Iterator(im)], im.info


def _red(frame) -> int:
    """Pixels of red, or of red at 30 % over white (a held rod): G = B well below R."""
    a = np.asarray(frame).astype(int)
    r, g, b = a[:, :, 0], a[:, :, 1], a[:, :, 2]
    return int(((r > 200) & (r - g > 60) & (np.abs(g - b) < 15)).sum())


def _run_derived(robot, x0, u, dt, duration, stride=None, method="rk4", use_counts=True):
    """The blocks of a run through Derived, as the command does; (derived, stats)."""
    lower, upper = check_stops(robot)
    model = engine.model_for(robot, "double", method)
    stats = engine.new_stats()
    run = engine.rk4 if method == "rk4" else engine.adaptive
    steps, last = engine.plan(dt, duration)
    more = derived.Derived(model, robot, x0, u, lower, upper, steps + 1 + (last > 0),
                           frame_stride=stride)
    for block in run(robot, x0, u, dt, duration, lower=lower, upper=upper, stats=stats, model=model):
        more.columns(*block, block.contacts if use_counts else None)
    return more, stats, model


@pytest.fixture(scope="module")
def seed_gif(tmp_path_factory):
    """The newcomer's command, as docs/simulation.md gives it, in a fresh folder."""
    place = tmp_path_factory.mktemp("seed")
    t0 = time.perf_counter()
    res = subprocess.run([str(GEN_RP), "simulate", "--links", "3", "--animate", "out/rp3.gif"],
                         cwd=place, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    return place, res, seconds


@pytest.mark.slow
def test_the_seeds_example_in_one_command(seed_gif):
    place, res, seconds = seed_gif
    assert res.returncode == 0, res.stderr
    gif = place / "out" / "rp3.gif"
    frames, info = _frames(gif)
    assert len(frames) == 39 and frames[0].size == (512, 400)  # 0, 0.04, ..., 1.48 s and 1.5 s
    assert info["duration"] == 40 and info["loop"] == 0      # 25 fps, looping
    assert (place / "out" / "sim_rp3.csv").exists() and (place / "out" / "sim_rp3.png").exists()
    assert "wrote out/rp3.gif (39 frames at 25 fps" in res.stdout
    assert "animating rp3.gif" in res.stderr  # tqdm's bar
    print(f"seed's example: {gif.stat().st_size} bytes, {seconds:.1f} s")


@pytest.mark.slow
def test_the_gif_is_the_same_every_time_and_quiet_is_quiet(seed_gif, tmp_path):
    place, _, _ = seed_gif
    res = subprocess.run([str(GEN_RP), "simulate", "-q", "--animate", "a.gif", "--csv", "a.csv",
                          "--no-plot"], cwd=tmp_path, capture_output=True, text=True)
    assert res.returncode == 0 and res.stderr == "" and res.stdout == ""
    assert (tmp_path / "a.gif").read_bytes() == (place / "out" / "rp3.gif").read_bytes()


@pytest.mark.slow
def test_held_links_are_drawn_red(seed_gif):
    """The seed's run: nothing held at t = 0; l3 held at 0 from 0.25 s (frame 7, 0.28 s)."""
    frames, _ = _frames(seed_gif[0] / "out" / "rp3.gif")
    assert _red(frames[0]) == 0
    assert _red(frames[7]) > 500


def test_the_drawing_is_the_models(tmp_path):
    """O_{i+1} - O_i = l_i x_i (P_frame_origins against the rotations of docs/model.md), x_n
    is P_tip_pose's, every rod reaches L_i back from its tip, O_{n+1} is the CSV's tip."""
    robot = load_robot(ROOT / "examples" / "spatial.toml")
    lower, upper = check_stops(robot)
    x0 = np.r_[simulate.default_state(robot, lower, upper), np.zeros(robot.ndof)]
    more, _, model = _run_derived(robot, x0, 0.5, 1e-3, 0.3, stride=20)
    rows = more.frames.rows()
    geo = animate.geometry(model, robot, rows)
    N, O = robot.ndof, geo["origins"]
    q, l = animate.values(robot, rows[:, 1:1 + N])
    x = animate.axes_x(robot, q)
    np.testing.assert_allclose(O[:, 1:] - O[:, :-1], l[:, :, None] * x, atol=1e-13)
    position, rotation = model.tip_pose(rows[:, 1:1 + N])
    np.testing.assert_allclose(x[:, -1], rotation[:, :, 0], atol=1e-13)
    np.testing.assert_allclose(O[:, -1], position, atol=1e-13)
    L = np.array([link.L for link in robot.links])
    np.testing.assert_allclose(np.linalg.norm(O[:, 1:] - geo["back"], axis=2), np.broadcast_to(L, l.shape),
                               rtol=1e-12)
    assert len(rows) == 16 and rows[-1, 0] == 0.3


@pytest.mark.parametrize("robot,planar", [
    (Robot(3), "xy"), (Robot(3, alpha=(0, "pi", 0)), "xy"), (Robot(3, alpha=("pi/2", 0, 0)), "xz"),
    (Robot(3, alpha=(0, "pi/2", 0)), None), ("spatial", None),
], ids=["seed", "twist-pi", "tilted-plane", "twisted", "spatial.toml"])
def test_planar_arms_in_2d_others_in_3d(robot, planar):
    robot = load_robot(ROOT / "examples" / "spatial.toml") if robot == "spatial" else robot
    lower, upper = check_stops(robot)
    x0 = np.r_[simulate.default_state(robot, lower, upper), np.zeros(robot.ndof)]
    x0[robot.ndof:] = 0.3  # move every coordinate
    more, _, model = _run_derived(robot, x0, 1.0, 1e-3, 0.2, stride=10)
    geo = animate.geometry(model, robot, more.frames.rows())
    flat = animate.plane(np.concatenate([geo["origins"].reshape(-1, 3), geo["back"].reshape(-1, 3)]),
                         robot.gravity_value)
    if planar is None:
        assert flat is None
    else:
        assert flat is not None and sorted(label[0] for label in flat[1]) == sorted(planar)


def test_a_contact_released_within_its_step_is_found():
    """Here P_simulate counts 5 contacts; only 3 leave a held row.  The blocks' counts (the
    steps run again one at a time) split the balance at all 5: T + V - W then holds to
    RK4's accuracy between them, and RK4 and DOP853 dissipate the same energy."""
    robot = Robot(3)
    x0 = np.r_[-1.2, 0.3, 0.3, 0.5, 0.5, 0.5, 0, 0, 0, 0.5, -0.5, 0.5]
    u = np.r_[0, 0, 0, -60, -40, -20]
    blind, stats, _ = _run_derived(robot, x0, u, 1e-3, 1.5, use_counts=False)
    assert stats["contacts"] == 5 and blind.seen == 3 and blind.drift > 1.0
    more, stats, _ = _run_derived(robot, x0, u, 1e-3, 1.5)
    assert more.seen == 5 and more.drift < 1e-8, more.drift
    ada, s_ada, _ = _run_derived(robot, x0, u, 1e-3, 1.5, method="adaptive")
    assert ada.seen == s_ada["contacts"] == 5 and ada.drift < 1e-8
    assert abs(more.dissipated - ada.dissipated) < 1e-6 * more.dissipated and more.dissipated > 1


@pytest.mark.slow
def test_frames_follow_fps_and_speed(tmp_path):
    """0.5 s at dt = 1 ms: 10 fps is a frame every 100 rows (6 frames, 100 ms each); at
    --speed 2 every 200 rows and the last (4 frames)."""
    for args, count, ms in ((["--fps", "10"], 6, 100), (["--fps", "10", "--speed", "2"], 4, 100)):
        res = subprocess.run([str(GEN_RP), "simulate", "-q", "--duration", "0.5", "--csv", "a.csv",
                              "--no-plot", "--animate", "a.gif", *args], cwd=tmp_path,
                             capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
        frames, info = _frames(tmp_path / "a.gif")
        assert len(frames) == count and info["duration"] == ms
    assert animate.stride(1e-3, 25, 1) == 40 and animate.frame_count(1501, 40) == 39
    assert animate.frame_count(1500, 50) == 31 and animate.frame_count(1, 40) == 1


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not on PATH")
def test_an_mp4_where_ffmpeg_is_present(tmp_path):
    res = subprocess.run([str(GEN_RP), "simulate", "-q", "--duration", "0.5", "--csv", "a.csv", "--no-plot",
                          "--animate", "a.mp4"], cwd=tmp_path, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "a.mp4").read_bytes()[4:8] == b"ftyp"
    probe = shutil.which("ffprobe")
    if probe:
        out = subprocess.run([probe, "-v", "error", "-count_frames", "-select_streams", "v:0",
                              "-show_entries", "stream=nb_read_frames,width,height", "-of", "csv=p=0", "a.mp4"],
                             cwd=tmp_path, capture_output=True, text=True).stdout.strip()
        assert out == "512,400,14", out  # 0, 0.04, .., 0.48 s and 0.5 s


# --- bad input: one line, exit 2, nothing written --------------------------------------------

def _env(args):
    """For an .mp4: a PATH without ffmpeg (this interpreter's folder only; the command
    stops before it would need a C compiler)."""
    return dict(os.environ, PATH=str(Path(sys.executable).parent)) if "x.mp4" in args else None


BAD = [
    (["--animate", "x.avi"], ["--animate x.avi", "must end in .gif or .mp4"]),
    (["--animate", "x"], ["must end in .gif or .mp4"]),
    (["--animate", "x.mp4"], ["needs ffmpeg on PATH"]),
    (["--animate", "x.gif", "--fps", "0"], ["--fps"]),
    (["--animate", "x.gif", "--fps", "nan"], ["--fps"]),
    (["--animate", "x.gif", "--fps", "500"], ["--fps", "(0, 100]"]),
    (["--animate", "x.gif", "--speed", "0"], ["--speed"]),
    (["--animate", "x.gif", "--speed", "-inf"], ["--speed"]),
    (["--fps", "10"], ["--fps and --speed are for --animate"]),
    (["--animate", "x.gif", "--duration", "100"], ["2501 frames, more than 1500", "--speed"]),
    (["--animate", "s.csv.gif", "--csv", "s.csv.gif"], ["--csv and --animate name the same file"]),
    (["--animate", "sub"], ["'sub' is a folder"]),
    (["--animate", "s.csv/x.gif"], ["--animate", "cannot write there"]),
    (["--animate", "x.gif", "--fps", "x"], ["--fps"]),
]


@pytest.mark.parametrize("args,words", [b if k < 3 else pytest.param(*b, marks=pytest.mark.slow)
                                        for k, b in enumerate(BAD)], ids=[" ".join(a) for a, _ in BAD])
def test_bad_animate_options_exit_2_and_write_nothing(tmp_path, args, words):
    (tmp_path / "sub").mkdir()
    for name in ("s.csv", "s.png"):
        (tmp_path / name).write_bytes(OLD)
    before = sorted(p.name for p in tmp_path.iterdir())
    if "--csv" not in args:
        args = args + ["--csv", "s.csv"]
    res = subprocess.run([str(GEN_RP), "simulate", *args, "--png", "s.png"], cwd=tmp_path,
                         capture_output=True, text=True, env=_env(args))
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert lines[0].startswith("gen-rp simulate: error: ") and all(w in lines[0] for w in words), lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "s.csv").read_bytes() == OLD and (tmp_path / "s.png").read_bytes() == OLD
    assert not list((tmp_path / "sub").iterdir())


def test_an_animation_failing_late_replaces_nothing(tmp_path, monkeypatch, capsys):
    """The GIF is staged with the CSV and the PNG: if drawing it fails, none is replaced."""
    for name in ("s.csv", "s.png", "s.gif"):
        (tmp_path / name).write_bytes(OLD)

    def broken(fh, *args, **kw):
        fh.write(b"half a gif")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(animate, "render", broken)
    files = [str(tmp_path / n) for n in ("s.csv", "s.png", "s.gif")]
    with pytest.raises(SystemExit) as exc:
        simulate.main(["--duration", "0.05", "--csv", files[0], "--png", files[1], "--animate", files[2]])
    assert exc.value.code == 1
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and "No space left on device" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.csv", "s.gif", "s.png"]
    assert all(Path(f).read_bytes() == OLD for f in files)


def test_the_summaries_keep_their_rows_and_no_block():
    """Strided keeps rows 0, k, 2k, .. and the last, across blocks; neither summary holds
    a view of a block (that kept every block of a long run alive: 211 MB instead of 173 MB
    resident for 1e6 steps of rp10)."""
    import weakref

    from gen_rp.simulate.trace import Decimated, Strided

    keep = Strided(3)
    rows = np.arange(11.0)[:, None] * [1, 10]
    for a, b in ((0, 4), (4, 9), (9, 11)):
        keep.add(rows[a:b])
    np.testing.assert_array_equal(keep.rows()[:, 0], [0, 3, 6, 9, 10])
    for keeper in (Strided(3), Decimated(10), Decimated(10**6)):
        block = np.random.default_rng(1).random((100, 5))
        ref = weakref.ref(block)
        keeper.add(block)
        del block
        assert ref() is None, type(keeper).__name__

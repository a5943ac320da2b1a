"""`gen-rp simulate --animate FILE.gif|FILE.mp4`: the arm moving, one frame every `stride`
rows of the trace (derived.Derived keeps them as the run goes), drawn by matplotlib and
written by its own writers (PillowWriter for GIF, FFMpegWriter for MP4 where ffmpeg is on
PATH) into a private folder, then handed to files.write_paths.

Each frame (docs/model.md): link i from O_i to O_{i+1} = O_i + l_i x_i (P_frame_origins),
over it the rod's whole extent eta in [l_i - L_i, l_i] along x_i from O_i, so that the
telescoping shows; a link is red while a stop holds one of its coordinates, and a star
marks its joint for a moment after a contact.  An arm whose points all stay in one plane
through O_1 is drawn in 2-D in that plane, any other in 3-D.
"""
from __future__ import annotations

import math
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..description import Robot

KINDS = {".gif": "GIF", ".mp4": "MP4"}
FPS = 25.0            # frames per second of video (default)
MAX_FPS = 100.0       # a GIF counts its delays in hundredths of a second
MAX_FRAMES = 1500     # PillowWriter holds every frame until the end (about 0.6 MB each)
FLASH = 0.2           # s of video that a contact's star stays
SIZE, DPI = (6.4, 5.0), 80


def problem(path: Path, fps: float, speed: float, dt: float, rows: int):
    """What is wrong with --animate path at these numbers (one line), or None; rows: the
    trace's, one every dt."""
    kind = KINDS.get(path.suffix.lower())
    if kind is None:
        return f"--animate {path}: the file must end in .gif or .mp4"
    if not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        return f"--fps must be a number of frames per second in (0, {MAX_FPS:g}], got {fps:g}"
    if not (math.isfinite(speed) and speed > 0):
        return f"--speed must be a positive number (simulated seconds per second of video), got {speed:g}"
    if kind == "MP4":
        from matplotlib.animation import FFMpegWriter

        if not FFMpegWriter.isAvailable():
            return f"--animate {path}: an .mp4 needs ffmpeg on PATH (not found); write a .gif"
    frames = frame_count(rows, stride(dt, fps, speed))
    if frames > MAX_FRAMES:
        return (f"--animate: {frames} frames, more than {MAX_FRAMES}; raise --speed (simulated "
                "seconds per second of video) or lower --fps")
    return None


def stride(dt: float, fps: float, speed: float) -> int:
    """Rows of the trace per frame: a frame every speed / fps simulated seconds, at least dt."""
    return max(1, round(speed / (fps * dt)))


def frame_count(rows: int, every: int) -> int:
    """Frames of a trace of `rows` rows: rows 0, every, 2 every, ... and the last."""
    return -(-rows // every) + ((rows - 1) % every != 0)


def values(robot: Robot, theta) -> tuple:
    """(q, l), (F, n) each: every link's angle and extension, free (theta) or fixed."""
    theta = np.atleast_2d(theta)
    q, l = np.zeros((len(theta), robot.n)), np.zeros((len(theta), robot.n))
    for i, link in enumerate(robot.links):
        cq, cl = robot.coord("q", i), robot.coord("l", i)
        q[:, i] = theta[:, cq.index] if cq else float(link.angle)
        l[:, i] = theta[:, cl.index] if cl else float(link.extension)
    return q, l


def axes_x(robot: Robot, q) -> np.ndarray:
    """x_i in the base frame, (F, n, 3): column 0 of ^0R_i = A_1 .. A_i, A_i = Rx(alpha_i) Rz(q_i)."""
    F = len(q)
    R = np.broadcast_to(np.eye(3), (F, 3, 3)).copy()
    out = np.zeros((F, robot.n, 3))
    for i, alpha in enumerate(robot.alpha):
        ca, sa = math.cos(float(alpha)), math.sin(float(alpha))
        Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        c, s = np.cos(q[:, i]), np.sin(q[:, i])
        Rz = np.zeros((F, 3, 3))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1
        R = R @ Rx @ Rz
        out[:, i] = R[:, :, 0]
    return out


def geometry(model, robot: Robot, frames) -> dict:
    """What each frame draws, from the rows of Derived.frames: t (F,), origins O_1 .. O_{n+1}
    (F, n + 1, 3), the rods' back ends O_i + (l_i - L_i) x_i (F, n, 3), held (F, n) per
    link, contact (F, n): a contact on the link since the frame before, and the names of
    the held coordinates."""
    N = robot.ndof
    t, theta = frames[:, 0], frames[:, 1:1 + N]
    held, count = frames[:, 1 + 2 * N:1 + 3 * N] > 0, frames[:, 1 + 3 * N:1 + 4 * N]
    origins = np.asarray(model.frame_origins(theta), float).reshape(len(t), robot.n + 1, 3)
    q, l = values(robot, theta)
    L = np.array([link.L for link in robot.links])
    back = origins[:, :-1] + (l - L)[:, :, None] * axes_x(robot, q)
    new = np.diff(count, axis=0, prepend=count[:1]) > 0
    per_link = lambda a: np.stack([a[:, [c.index for c in robot.coords if c.link == i]].any(axis=1)
                                   for i in range(robot.n)], axis=1)  # noqa: E731
    names = [", ".join(f"{c.name} = {theta[f, c.index]:.4g}" for c in robot.coords if held[f, c.index])
             for f in range(len(t))]
    return dict(t=t, origins=origins, back=back, held=per_link(held), contact=per_link(new), names=names)


def plane(points, gravity=(0.0, 0.0, 0.0)):
    """(basis (2, 3), axis labels) of the plane through the base origin that holds every
    point (M, 3) to 1e-9 of their extent, or None: draw in 3-D.  A base-frame plane keeps
    its axes (the one most along gravity drawn upwards); another plane its principal axes."""
    points = np.asarray(points, float).reshape(-1, 3)
    scale = float(np.max(np.abs(points))) if points.size else 0.0
    tol = 1e-9 * max(scale, 1e-300)
    g = np.asarray(gravity, float)
    for drop in (2, 1, 0):
        if np.max(np.abs(points[:, drop])) <= tol:
            keep = [a for a in range(3) if a != drop]
            if abs(g[keep[0]]) > abs(g[keep[1]]):
                keep.reverse()  # gravity along the vertical axis
            return np.eye(3)[keep], [f"{'xyz'[a]}_0 (m)" for a in keep]
    _, s, vt = np.linalg.svd(points, full_matrices=False)
    if s[2] <= 1e-9 * s[0]:
        return vt[:2], ["in-plane axis 1 (m)", "in-plane axis 2 (m)"]
    return None


def _limits(points, dims):
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-3) * 1.08
    return [(centre[k] - half, centre[k] + half) for k in range(dims)]


def _writer(kind: str, fps: float):
    """matplotlib's writer, fed the canvas as it is (blitted) rather than a whole redraw of
    the figure per frame (savefig: five times slower, mostly the tick labels)."""
    from matplotlib.animation import FFMpegWriter, PillowWriter
    from PIL import Image

    class Gif(PillowWriter):
        def grab_frame(self, **_):
            self._frames.append(Image.fromarray(np.asarray(self.fig.canvas.buffer_rgba())).convert("RGB"))

    class Mp4(FFMpegWriter):
        def grab_frame(self, **_):
            self._proc.stdin.write(np.asarray(self.fig.canvas.buffer_rgba()).tobytes())

    if kind == "GIF":
        return Gif(fps=fps)
    return Mp4(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])


def render(fh, path: Path, model, robot: Robot, frames, fps: float, speed: float, quiet=False):
    """Draw the frames (Derived.frames rows) at fps frames per second of video and write the
    file (kind by path's suffix) to the binary file fh; a progress bar on stderr unless quiet."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from tqdm import tqdm

    geo = geometry(model, robot, frames)
    O, B = geo["origins"], geo["back"]
    every = np.concatenate([O.reshape(-1, 3), B.reshape(-1, 3)])
    flat = plane(every, robot.gravity_value)
    fig = Figure(figsize=SIZE, dpi=DPI)
    canvas = FigureCanvasAgg(fig)
    if flat is None:
        ax = fig.add_subplot(projection="3d")
        project = lambda P: P  # noqa: E731
        dims, labels = 3, ["x_0 (m)", "y_0 (m)", "z_0 (m)"]
    else:
        ax = fig.add_subplot()
        project = lambda P: P @ flat[0].T  # noqa: E731
        dims, labels = 2, flat[1]
    for (lo, hi), label, axis in zip(_limits(project(every), dims), labels, "xyz"):
        getattr(ax, f"set_{axis}lim")(lo, hi)
        getattr(ax, f"set_{axis}label")(label)
    if dims == 2:
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
    else:
        ax.set_box_aspect((1, 1, 1))

    moving = []

    def line(still=False, **kw):
        artist = ax.plot(*([[]] * dims), **kw)[0]
        if not still:
            artist.set_animated(True)  # drawn per frame over the still background
            moving.append(artist)
        return artist

    def put(artist, P):
        P = np.atleast_2d(project(P))
        if dims == 2:
            artist.set_data(P[:, 0], P[:, 1])
        else:
            artist.set_data_3d(P[:, 0], P[:, 1], P[:, 2])

    n = robot.n
    path_line = line(color="0.6", lw=1)
    rods = [line(lw=9, alpha=0.3, solid_capstyle="butt") for _ in range(n)]
    links = [line(lw=3, solid_capstyle="round") for _ in range(n)]
    joints = line(ls="none", marker="o", ms=5, color="k")
    tip = line(ls="none", marker="s", ms=5, color="k")
    stars = line(ls="none", marker="*", ms=16, color="red")
    put(line(True, ls="none", marker="^", ms=11, color="0.4"), O[0, :1])
    text = fig.text(0.02, 0.93, "", family="monospace", fontsize=9, va="top", animated=True)
    moving.append(text)
    fig.text(0.02, 0.01, "bar: rod [l_i - L_i, l_i] along x_i; line: O_i to O_i+1; red: held at a "
             "stop; *: contact", fontsize=7, color="0.3")
    fig.suptitle(f"{robot.name}: {n}-link arm ({', '.join(robot.joints)})"
                 + ("" if speed == 1 else f", {speed:g}x"), x=0.02, ha="left", fontsize=10)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.14, top=0.87)
    canvas.draw()
    still = canvas.copy_from_bbox(fig.bbox)
    flash = max(1, round(FLASH * fps))
    kind = KINDS[path.suffix.lower()]
    with tempfile.TemporaryDirectory(prefix="gen-rp-animate-") as tmp:
        out = Path(tmp) / f"animation{path.suffix.lower()}"
        writer = _writer(kind, fps)
        with writer.saving(fig, str(out), DPI), \
                tqdm(total=len(geo["t"]), desc=f"animating {path.name}", unit="frame",
                     file=sys.stderr, disable=quiet, mininterval=0.5, leave=False) as bar:
            for f in range(len(geo["t"])):
                put(path_line, O[:f + 1, -1])
                for i in range(n):
                    colour = "red" if geo["held"][f, i] else f"C{i}"
                    put(rods[i], np.stack([B[f, i], O[f, i + 1]]))
                    put(links[i], O[f, i:i + 2])
                    rods[i].set_color(colour)
                    links[i].set_color(colour)
                put(joints, O[f, :-1])
                put(tip, O[f, -1:])
                recent = geo["contact"][max(0, f - flash + 1):f + 1].any(axis=0)
                put(stars, O[f, :-1][recent] if recent.any() else np.zeros((0, 3)))
                held = geo["names"][f]
                text.set_text(f"t = {geo['t'][f]:8.4f} s" + (f"   held: {held}" if held else ""))
                canvas.restore_region(still)
                for artist in moving:
                    fig.draw_artist(artist)
                writer.grab_frame()
                bar.update()
        with open(out, "rb") as src:
            shutil.copyfileobj(src, fh)

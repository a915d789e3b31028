"""The formation moving: an MP4 or GIF of a run, and the frames of the HTML player.

Both show what the trajectory figure shows at a few instants, at every frame: each
robot as a disc of its radius r with its heading, the formation links (each follower
to its own leader, dashed), the path so far as a trail, and the time.

- :func:`frame_indices` picks the samples shown: evenly spaced in time, at most
  ``max_frames`` of them, so a long run is decimated and the file's size stays bounded
  (about ``max_frames`` times the size of one frame, whatever the duration).
- :func:`write_animation` renders them with matplotlib (a :class:`~matplotlib.figure.Figure`
  on the Agg canvas, no pyplot) into ``.mp4`` (H.264 by the ffmpeg that the
  ``imageio-ffmpeg`` package ships, no system ffmpeg needed) or ``.gif`` (Pillow).
- :func:`animation_frames` is the same decimated poses as JSON-ready data, which
  :mod:`runtime.base.markup` draws on an HTML canvas in ``report.html`` (a few kB of poses
  instead of a video).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from runtime.base.errors import FormationError
from runtime.results.figures import ROBOT_COLOURS
from runtime.team.log import SimulationLog

FORMATS = (".mp4", ".gif")
#: Most frames of an animation by default (20 fps: 10 s of video).
MAX_FRAMES = 200
#: Digits kept of the poses in the HTML player's data (0.1 mm, 1e-4 rad).
DIGITS = 4


def frame_indices(t: np.ndarray, *, fps: float = 20.0, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """The samples of ``t`` shown, evenly spaced in time: one per ``1 / fps`` s of the run
    (real time), decimated to at most ``max_frames``; always the first and the last sample.

    >>> frame_indices(np.arange(0, 10.001, 0.001), fps=2, max_frames=5).tolist()
    [0, 2500, 5000, 7500, 10000]
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        raise FormationError("the log has no samples to animate")
    if int(max_frames) < 2:
        raise FormationError(f"max_frames must be >= 2, got {max_frames}")
    if not fps > 0:
        raise FormationError(f"fps must be > 0, got {fps}")
    span = float(t[-1] - t[0])
    n = int(min(int(max_frames), max(2, math.floor(span * fps) + 1), t.size))
    wanted = np.linspace(t[0], t[-1], n)
    idx = np.searchsorted(t, wanted).clip(0, t.size - 1)
    return np.unique(idx)


def _bounds(q: np.ndarray, radius: float) -> tuple[float, float, float, float]:
    """Axis limits ``(x0, x1, y0, y1)`` holding every pose, with a margin."""
    x, y = q[..., 0], q[..., 1]
    pad = max(3.0 * radius, 0.05 * max(np.ptp(x), np.ptp(y), 1e-9))
    return (
        float(x.min() - pad),
        float(x.max() + pad),
        float(y.min() - pad),
        float(y.max() + pad),
    )


def animation_frames(log: SimulationLog, *, max_frames: int = MAX_FRAMES) -> dict:
    """The decimated run as JSON-ready data for the HTML player.

    Keys: ``t`` (frame times [s]), ``q`` (per frame, per robot ``[x, y, theta]``, rounded
    to :data:`DIGITS`), ``robot_ids``, ``leader_index`` (per follower, the robot index of
    its leader), ``radius`` [m], ``bounds`` (``[x0, x1, y0, y1]``), ``colours``,
    ``controller``, ``scenario``.
    """
    idx = frame_indices(log.t, fps=max_frames / max(float(log.t[-1] - log.t[0]), 1e-9),
                        max_frames=max_frames)  # fmt: skip
    q = log.q[idx]
    return {
        "t": np.round(log.t[idx], 3).tolist(),
        "q": np.round(q, DIGITS).tolist(),
        "robot_ids": log.robot_ids.tolist(),
        "leader_index": log.leader_index.tolist(),
        "radius": float(log.radius),
        "bounds": [round(b, DIGITS) for b in _bounds(log.q, log.radius)],
        "colours": [ROBOT_COLOURS[n % len(ROBOT_COLOURS)] for n in range(log.n_robots)],
        "controller": log.controller,
        "scenario": log.scenario,
    }


def _write_mp4(path: Path, frames: Iterator[np.ndarray], fps: int) -> None:
    """H.264 through the ffmpeg binary that ``imageio-ffmpeg`` ships (no system ffmpeg)."""
    import imageio_ffmpeg  # type: ignore[import-untyped]

    first = next(frames)
    h, w = first.shape[:2]
    gen = imageio_ffmpeg.write_frames(
        str(path),
        (w, h),
        pix_fmt_in="rgba",
        pix_fmt_out="yuv420p",
        fps=fps,
        codec="libx264",
        macro_block_size=8,
        ffmpeg_log_level="error",
        output_params=["-fflags", "+bitexact", "-map_metadata", "-1"],
    )
    gen.send(None)
    for frame in itertools.chain([first], frames):
        gen.send(np.ascontiguousarray(frame))
    gen.close()


def _write_gif(path: Path, frames: Iterator[np.ndarray], fps: int) -> None:
    """An animated GIF (Pillow, a dependency of matplotlib), looping."""
    from PIL import Image

    images = [
        Image.fromarray(f[..., :3]).quantize(colors=64, dither=Image.Dither.NONE) for f in frames
    ]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=max(1, round(1000 / fps)),
        loop=0,
        optimize=False,
    )


def write_animation(
    log: SimulationLog,
    path: Path | str,
    *,
    fps: int = 20,
    max_frames: int = MAX_FRAMES,
    dpi: int = 80,
    title: str | None = None,
) -> Path:
    """Render ``log`` into ``path`` (``.mp4`` or ``.gif``) and return it.

    One frame per ``1 / fps`` s of the run, at most ``max_frames`` (:func:`frame_indices`);
    a 6 x 5 inch figure at ``dpi``.
    """
    path = Path(path)
    if path.suffix not in FORMATS:
        raise FormationError(f"{path}: an animation is {' or '.join(FORMATS)}, not {path.suffix!r}")
    if log.n_samples < 1:
        raise FormationError("the log has no samples to animate")
    idx = frame_indices(log.t, fps=fps, max_frames=max_frames)
    q, t, r = log.q, log.t, log.radius
    lead = log.leader_index.tolist()
    ids = log.robot_ids.tolist()
    n = log.n_robots
    centre = q.mean(axis=1, keepdims=True)  # the team's centre, the close-up's origin
    rel = q[..., :2] - centre[..., :2]
    half = float(np.abs(rel).max()) + 3.0 * r
    with matplotlib.rc_context({"font.family": "DejaVu Sans", "font.size": 9}):
        fig = Figure(figsize=(9.0, 4.5), dpi=dpi, layout="constrained")
        FigureCanvasAgg(fig)
        overview, close = fig.subplots(1, 2, width_ratios=(1.6, 1.0))
        x0, x1, y0, y1 = _bounds(q, r)
        overview.set_xlim(x0, x1)
        overview.set_ylim(y0, y1)
        overview.set_xlabel("x [m]")
        overview.set_ylabel("y [m]")
        close.set_xlim(-half, half)
        close.set_ylim(-half, half)
        close.set_xlabel("x - x_c [m]")
        close.set_ylabel("y - y_c [m]")
        close.set_title("close-up, around the team's centre c", fontsize=8)
        for ax in (overview, close):
            ax.set_aspect("equal", adjustable="box")
            ax.grid(True, alpha=0.3)
        fig.suptitle(title or f"{log.scenario}: {log.controller}")
        colours = [ROBOT_COLOURS[k % len(ROBOT_COLOURS)] for k in range(n)]
        views = []  # per axes: (trails, links, discs, headings), positions offset by ``shift``
        for ax in (overview, close):
            trails = [ax.plot([], [], color=colours[k], lw=0.8, alpha=0.6)[0] for k in range(n)]
            links = [ax.plot([], [], "k--", lw=0.8)[0] for _ in lead]
            discs = [Circle((0.0, 0.0), r, fill=False, ec=colours[k], lw=1.5) for k in range(n)]
            for disc in discs:
                ax.add_patch(disc)
            heads = [ax.plot([], [], color=colours[k], lw=1.5)[0] for k in range(n)]
            views.append((ax, trails, links, discs, heads))
        for k in range(n):
            views[0][1][k].set_label(("leader" if k == 0 else "follower") + f" {ids[k]}")
        overview.legend(loc="upper right", fontsize=7)
        clock = overview.text(
            0.02, 0.97, "", transform=overview.transAxes, va="top", family="monospace"
        )
        dynamic = [a for v in views for group in v[1:] for a in group]
        dynamic.append(clock)
        for artist in dynamic:
            artist.set_animated(True)  # drawn per frame over the fixed background
        canvas = fig.canvas
        assert isinstance(canvas, FigureCanvasAgg)
        canvas.draw()  # lay the figure out once, then keep it fixed for every frame
        fig.set_layout_engine("none")
        background = canvas.copy_from_bbox(fig.bbox)
        shown = q[idx]  # the trail runs through the frames' poses
        shown_rel = rel[idx]

    def frames() -> Iterator[np.ndarray]:
        for j, m in enumerate(idx.tolist()):
            for v, (_ax, trails, links, discs, heads) in enumerate(views):
                off = (0.0, 0.0) if v == 0 else (float(centre[m, 0, 0]), float(centre[m, 0, 1]))
                path_xy = shown[: j + 1, :, :2] if v == 0 else shown_rel[: j + 1]
                for k in range(n):
                    x, y, th = q[m, k, 0] - off[0], q[m, k, 1] - off[1], q[m, k, 2]
                    trails[k].set_data(path_xy[:, k, 0], path_xy[:, k, 1])
                    discs[k].center = (x, y)
                    heads[k].set_data(
                        [x, x + 1.8 * r * math.cos(th)], [y, y + 1.8 * r * math.sin(th)]
                    )
                for f, li in enumerate(lead):
                    a, b = q[m, li], q[m, f + 1]
                    links[f].set_data(
                        [a[0] - off[0], b[0] - off[0]], [a[1] - off[1], b[1] - off[1]]
                    )
            clock.set_text(f"t = {t[m]:6.2f} s")
            canvas.restore_region(background)
            for ax, trails, links, discs, heads in views:
                for artist in (*trails, *links, *discs, *heads):
                    ax.draw_artist(artist)
            overview.draw_artist(clock)
            yield np.asarray(canvas.buffer_rgba()).copy()

    path.parent.mkdir(parents=True, exist_ok=True)
    (_write_gif if path.suffix == ".gif" else _write_mp4)(path, frames(), int(fps))
    return path

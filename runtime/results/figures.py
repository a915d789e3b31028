"""PNG figures in the style of the paper's Fig. 5-12, rendered without a display.

Input is a :class:`runtime.team.log.SimulationLog` (its ``radius`` sizes the robots'
discs). Comparisons take a mapping ``{controller name: log}`` whose logs share
the scenario (same followers, same time grid not required).

Figures (each function writes one PNG and returns its path):

- :func:`trajectory_figure`        Fig. 5, 10, 11, 12: paths, robots as oriented discs
  at ``snapshots`` instants, dashed formation links (follower to its leader) at those
  instants, squares at the start positions.
- :func:`formation_shape_figure`   the formation's shape at a few instants in the team
  leader's frame, with the desired castor points (where a long path hides the shape).
- :func:`formation_states_figure`  Fig. 6: ``l`` and ``psi`` of every follower vs time
  for each controller, with the desired values dashed. ``psi`` is drawn as
  ``psi^d + wrap(psi - psi^d)`` so that a desired angle of ``pi`` (pentagon
  follower 3) does not show the (-pi, pi] wrap as a jump.
- :func:`controls_figure`          Fig. 7: ``alpha`` and ``beta`` of every follower.
- :func:`sliding_surfaces_figure`  Fig. 8: ``s_1``, ``s_2`` vs time and the 3-D
  trajectory ``(t, s_1, s_2)``.
- :func:`compensator_figure`       Fig. 9: ``d`` and ``d_hat`` per component.

Every time series is drawn over the whole run and, beside it, over the second half:
the window of ``metrics.json`` (:func:`runtime.results.metrics.window_mask`), annotated with its
numbers (computed by :func:`runtime.results.metrics.follower_metrics`, as ``metrics.json`` is), so
the start-up transient does not set the scale of the steady state. Subscripts name each
follower's own leader (``l_23`` for follower 3 of robot 2). Controllers have distinct
styles and a drawing order (:data:`CONTROLLER_STYLES`): R-A SMC (sat), dashed, is drawn
over the wider solid R-A SMC, so each stays visible where they coincide.

Rendering uses :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot,
no global state, no display) under a fixed style, and PNG metadata without the
``Software`` entry, so the same log gives byte-identical files.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.typing import RcKeyType
from mpl_toolkits.mplot3d.axes3d import Axes3D

from runtime.base.angles import wrap_angle
from runtime.results.metrics import follower_metrics, window_mask
from runtime.team.log import SimulationLog

#: Colours per robot (index 0 the leader) and per controller.
ROBOT_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
CONTROLLER_COLOURS = {
    "ra-smc": "#1f77b4",
    "smc": "#d62728",
    "ra-smc-sat": "#2ca02c",
    "ra-smc-ff": "#9467bd",
}
#: The colours' names, for captions that say which line is which.
COLOUR_NAMES = {"#1f77b4": "blue", "#d62728": "red", "#2ca02c": "green", "#9467bd": "purple"}
_FALLBACK = ("#9467bd", "#ff7f0e", "#8c564b", "#17becf")
#: Line style, width and drawing order per controller: R-A SMC wide and solid, R-A SMC
#: (sat) dashed and drawn over it, so where the two coincide both stay visible; the sole
#: SMC thin, beneath both.
CONTROLLER_STYLES: dict[str, dict[str, Any]] = {
    "smc": {"ls": "-", "lw": 0.8, "zorder": 2.0, "alpha": 0.85},
    "ra-smc": {"ls": "-", "lw": 2.2, "zorder": 2.1, "alpha": 0.9},
    "ra-smc-sat": {"ls": (0, (4, 2)), "lw": 1.1, "zorder": 2.2, "alpha": 1.0},
    "ra-smc-ff": {"ls": (0, (1, 1.5)), "lw": 1.3, "zorder": 2.3, "alpha": 1.0},
}
#: How each controller's line is drawn, in words (a caption's key to the lines).
STYLE_WORDS = {
    "smc": "thin solid",
    "ra-smc": "wide solid",
    "ra-smc-sat": "dashed",
    "ra-smc-ff": "dotted",
}
#: The window [s] of the moving RMS that the controls figure draws over the second half:
#: 100 periods of the paper's 1 ms controller, so 1 kHz chattering is averaged, not drawn.
RMS_WINDOW = 0.1
_FALLBACK_STYLE: dict[str, Any] = {"ls": (0, (1, 1.5)), "lw": 1.3, "zorder": 2.3, "alpha": 1.0}
#: Labels used in legends (the paper's names; the feed-forward variant is docs/feedforward.md's).
CONTROLLER_LABELS = {
    "ra-smc": "R-A SMC",
    "smc": "SMC",
    "ra-smc-sat": "R-A SMC (sat)",
    "ra-smc-ff": "R-A SMC + feed-forward",
}

_STYLE: dict[RcKeyType, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.0,
    "legend.fontsize": 7,
    "savefig.dpi": 100,
    "path.simplify": False,
    "svg.hashsalt": "formation-smc",
}
_METADATA = {"Software": None}


def describe_styles(names: list[str]) -> str:
    """The caption's key to the lines of ``names`` (in drawing order), e.g. ``R-A SMC wide
    solid blue, SMC thin solid red``: the same styles :func:`_style` draws."""
    words = []
    for j, name in enumerate(names):
        colour = _colour(name, j)
        words.append(
            f"{_label(name)} {STYLE_WORDS.get(name, 'dotted')} {COLOUR_NAMES.get(colour, colour)}"
        )
    return ", ".join(words)


def moving_rms(t: np.ndarray, y: np.ndarray, window: float = RMS_WINDOW) -> np.ndarray:
    """The RMS of ``y`` over the trailing ``window`` seconds at each sample (fewer samples
    at the start): ``sqrt(mean(y[k-n+1..k]^2))`` with ``n = window / dt`` samples."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if t.size < 2:
        return np.abs(y)
    n = max(int(round(window / float(np.median(np.diff(t))))), 1)
    c = np.concatenate([[0.0], np.cumsum(y**2)])
    k = np.arange(1, y.size + 1)
    lo = np.maximum(k - n, 0)
    return np.sqrt((c[k] - c[lo]) / (k - lo))


def _colour(name: str, j: int) -> str:
    return CONTROLLER_COLOURS.get(name, _FALLBACK[j % len(_FALLBACK)])


def _label(name: str) -> str:
    return CONTROLLER_LABELS.get(name, name)


def _style(name: str, j: int) -> dict[str, Any]:
    """Keyword arguments of ``plot`` for controller ``name`` (the ``j``-th of its figure)."""
    return {"color": _colour(name, j), "label": _label(name)} | CONTROLLER_STYLES.get(
        name, _FALLBACK_STYLE
    )


def _pair(log: SimulationLog, f: int) -> str:
    """The subscript ``ik`` of follower ``f``: its leader's robot number, then its own
    (``23`` for follower 3 of robot 2; ``2,13`` when a number has two digits)."""
    i = int(log.robot_ids[int(log.leader_index[f])])
    k = int(log.follower_ids[f])
    return f"{i}{k}" if i < 10 and k < 10 else f"{i},{k}"


def _second_half(t: np.ndarray) -> np.ndarray:
    """The samples of the metrics' window (``metrics.json``: the second half of the run)."""
    return window_mask(t, "second-half")


def _note(ax: Any, lines: list[str]) -> None:
    """A small box of numbers in the corner of a panel."""
    ax.text(
        0.02,
        0.96,
        "\n".join(lines),
        transform=ax.transAxes,
        va="top",
        ha="left",
        fontsize=6.5,
        family="monospace",
        bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": "#999", "alpha": 0.85},
        zorder=5,
    )


def _save(fig: Figure, path: Path | str, note: str | None = None) -> Path:
    """Write the PNG; ``note`` (the model the run used) goes in the bottom-right corner."""
    if note:
        fig.text(0.995, 0.002, note, ha="right", va="bottom", fontsize=6.5, color="#555")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, format="png", metadata=_METADATA)
    return path


def _new(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), layout="constrained")


def _follower_names(log: SimulationLog) -> list[str]:
    return [str(int(n)) for n in log.follower_ids.tolist()]


def trajectory_figure(
    log: SimulationLog,
    path: Path | str,
    *,
    snapshots: int = 6,
    title: str | None = None,
    note: str | None = None,
) -> Path:
    """Fig. 5/10/11/12: paths, oriented discs and dashed links at ``snapshots`` instants."""
    with matplotlib.rc_context(_STYLE):
        t, q = log.t, log.q
        ids = log.robot_ids.tolist()
        lead = log.leader_index.tolist()
        r = log.radius
        fig = _new(6.0, 5.0)
        ax = fig.add_subplot(1, 1, 1)
        times = np.linspace(t[0], t[-1], snapshots + 1)[1:] if snapshots > 0 else np.empty(0)
        idx = sorted({int(np.searchsorted(t, x).clip(0, t.size - 1)) for x in times})
        for n, rid in enumerate(ids):
            c = ROBOT_COLOURS[n % len(ROBOT_COLOURS)]
            name = "Leader" if n == 0 else "Follower"
            ax.plot(q[:, n, 0], q[:, n, 1], color=c, label=f"{name} {rid}")
            ax.plot(q[0, n, 0], q[0, n, 1], marker="s", ms=7, mfc="none", mec=c, mew=1.5)
            th0 = q[0, n, 2]
            ax.plot(
                [q[0, n, 0], q[0, n, 0] + 1.6 * r * math.cos(th0)],
                [q[0, n, 1], q[0, n, 1] + 1.6 * r * math.sin(th0)],
                color=c,
                lw=1.5,
            )
        for k in idx:
            for f, li in enumerate(lead):
                a, b = q[k, li], q[k, f + 1]
                ax.plot([a[0], b[0]], [a[1], b[1]], "k--", lw=0.8)
            for n in range(len(ids)):
                c = ROBOT_COLOURS[n % len(ROBOT_COLOURS)]
                x, y, th = q[k, n]
                ax.add_patch(Circle((x, y), r, fill=False, ec=c, lw=1.2))
                ax.plot([x, x + r * math.cos(th)], [y, y + r * math.sin(th)], color=c, lw=1.2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ctl = log.controller
        ax.set_title(title or (f"Formation trajectories ({_label(str(ctl))})" if ctl else ""))
        ax.legend(loc="best")
        return _save(fig, path, note)


def _metric_lines(
    logs: Mapping[str, SimulationLog], key: str, f: int, fmt: str, unit: str
) -> list[str]:
    """``<controller>: <metric>`` for follower ``f``, the numbers of ``metrics.json``."""
    out = []
    for name, log in logs.items():
        value = float(follower_metrics(log)[key][f])
        out.append(f"{_label(name):<13} {value:{fmt}} {unit}".rstrip())
    return out


def formation_states_figure(
    logs: Mapping[str, SimulationLog], path: Path | str, *, note: str | None = None
) -> Path:
    """Fig. 6: ``l_ik`` and ``psi_ik`` vs time for every controller, desired dashed; beside
    each, the second half (the window of ``metrics.json``) zoomed, with the RMS errors."""
    first = next(iter(logs.values()))
    names = _follower_names(first)
    desired = first.desired
    with matplotlib.rc_context(_STYLE):
        fig = _new(13.0, 2.1 * len(names) + 0.6)
        axes = fig.subplots(len(names), 4, squeeze=False)
        for j, (name, log) in enumerate(logs.items()):
            t, l, psi = log.t, log.l, log.psi
            m = _second_half(t)
            for f in range(len(names)):
                shown = desired[f, 1] + wrap_angle(psi[:, f] - desired[f, 1])
                for c, y in ((0, l[:, f]), (2, shown)):
                    axes[f, c].plot(t, y, **_style(name, j))
                    # the error, not the value: no offset notation on the zoom's axis
                    axes[f, c + 1].plot(t[m], y[m] - desired[f, c // 2], **_style(name, j))
        t = first.t
        for f in range(len(names)):
            ik = _pair(first, f)
            for c, (sym, unit, key) in enumerate(
                ((f"l_{{{ik}}}", "m", "rms_l"), (f"\\psi_{{{ik}}}", "rad", "rms_psi"))
            ):
                full, zoom = axes[f, 2 * c], axes[f, 2 * c + 1]
                full.axhline(desired[f, c], color="k", ls="--", lw=0.8, label="desired")
                zoom.axhline(0.0, color="k", ls="--", lw=0.8, label="desired")
                full.set_ylabel(f"${sym}$ [{unit}]")
                zoom.set_ylabel(f"${sym} - {sym}^d$ [{unit}]")
                full.set_xlim(t[0], t[-1])
                zoom.set_xlim(t[_second_half(t)][0], t[-1])
                _note(zoom, [f"RMS e, 2nd half [{unit}]"] + _metric_lines(logs, key, f, ".2e", ""))
        axes[0, 0].set_title("whole run")
        axes[0, 1].set_title("second half: the error (metrics.json window)")
        axes[0, 2].set_title("whole run")
        axes[0, 3].set_title("second half: the error (metrics.json window)")
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        axes[0, 0].legend(loc="best")
        return _save(fig, path, note)


def controls_figure(
    logs: Mapping[str, SimulationLog], path: Path | str, *, note: str | None = None
) -> Path:
    """Fig. 7: ``alpha_k`` and ``beta_k`` of every follower for every controller; beside
    each, the second half zoomed (the start-up transient sets the scale of the whole run)."""
    first = next(iter(logs.values()))
    names = _follower_names(first)
    with matplotlib.rc_context(_STYLE):
        fig = _new(13.0, 2.1 * len(names) + 0.6)
        axes = fig.subplots(len(names), 4, squeeze=False)
        for j, (name, log) in enumerate(logs.items()):
            t, u = log.t, log.u
            m = _second_half(t)
            for f in range(len(names)):
                for q in range(2):
                    axes[f, 2 * q].plot(t, u[:, f, q], **_style(name, j))
                    rms_u = moving_rms(t, u[:, f, q])  # 1 kHz chattering would be a solid band
                    axes[f, 2 * q + 1].plot(t[m], rms_u[m], **_style(name, j))
        t0, t1 = first.t[0], first.t[-1]
        for f, n in enumerate(names):
            for c in range(4):
                axes[f, c].set_xlim(first.t[_second_half(first.t)][0] if c % 2 else t0, t1)
            axes[f, 0].set_ylabel(f"$\\alpha_{{{n}}}$ [m/s$^2$]")
            axes[f, 2].set_ylabel(f"$\\beta_{{{n}}}$ [rad/s$^2$]")
            axes[f, 1].set_ylabel(f"moving RMS of $\\alpha_{{{n}}}$ [m/s$^2$]")
            axes[f, 3].set_ylabel(f"moving RMS of $\\beta_{{{n}}}$ [rad/s$^2$]")
            for q, unit in ((0, "m/s^3"), (1, "rad/s^3")):
                key = ("chatter_alpha", "chatter_beta")[q]
                _note(
                    axes[f, 2 * q + 1],
                    [f"chattering, 2nd half [{unit}]"] + _metric_lines(logs, key, f, ".3g", ""),
                )
        zoom = f"second half: RMS over {RMS_WINDOW * 1000:g} ms"
        for c, title in enumerate(("whole run", zoom, "whole run", zoom)):
            axes[0, c].set_title(title)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        axes[0, 0].legend(loc="best")
        return _save(fig, path, note)


def sliding_surfaces_figure(
    logs: Mapping[str, SimulationLog], path: Path | str, *, note: str | None = None
) -> Path:
    """Fig. 8: ``s_ik,1``, ``s_ik,2`` vs time (an inset zooms on the second half) and the
    3-D curve ``(t, s_1, s_2)``."""
    first = next(iter(logs.values()))
    names = _follower_names(first)
    with matplotlib.rc_context(_STYLE):
        fig = _new(11.0, 2.6 * len(names) + 0.5)
        axes = []
        for f in range(len(names)):
            row = [
                fig.add_subplot(len(names), 3, 3 * f + 1),
                fig.add_subplot(len(names), 3, 3 * f + 2),
            ]
            row.append(fig.add_subplot(len(names), 3, 3 * f + 3, projection="3d"))
            axes.append(row)
        insets = [
            [ax.inset_axes((0.42, 0.42, 0.55, 0.52)) for ax in row[:2]] for row in axes
        ]  # the second half, the window of metrics.json
        for j, (name, log) in enumerate(logs.items()):
            t, s = log.t, log.s
            m = _second_half(t)
            st = _style(name, j)
            for f in range(len(names)):
                for q in range(2):
                    axes[f][q].plot(t, s[:, f, q], **st)
                    insets[f][q].plot(t[m], s[m, f, q], **(st | {"label": None}))
                axes[f][2].plot(t, s[:, f, 0], s[:, f, 1], color=st["color"], lw=0.8)
        for row in insets:
            for ax in row:
                ax.tick_params(labelsize=6)
                ax.set_title("second half", fontsize=6, pad=2)
        for f in range(len(names)):
            ik = _pair(first, f)
            axes[f][0].set_ylabel(f"$s_{{{ik},1}}$ [m/s]")
            axes[f][1].set_ylabel(f"$s_{{{ik},2}}$ [rad/s]")
            ax3 = axes[f][2]
            assert isinstance(ax3, Axes3D)  # projection="3d" above
            ax3.set_box_aspect(None, zoom=0.85)
            ax3.set_xlabel("t [s]")
            ax3.set_ylabel(f"$s_{{{ik},1}}$")
            ax3.set_zlabel(f"$s_{{{ik},2}}$")
        for ax in axes[-1][:2]:
            ax.set_xlabel("t [s]")
        axes[0][0].legend(loc="lower right")  # the inset holds the upper right
        return _save(fig, path, note)


def compensator_figure(log: SimulationLog, path: Path | str, *, note: str | None = None) -> Path:
    """Fig. 9: the uncertainty ``d_ik`` (eq. 8) and the FIS output ``d_hat_ik`` (eq. 13),
    per component, over the whole run and zoomed on the second half, where the panel gives
    ``metrics.json``'s ``d_ratio_q`` = RMS(d_hat - d) / RMS(d) (0: d_hat tracks d; 1: no
    better than d_hat = 0)."""
    names = _follower_names(log)
    m = _second_half(log.t)
    ratios = follower_metrics(log)
    with matplotlib.rc_context(_STYLE):
        t, d, dh = log.t, log.d, log.d_hat
        fig = _new(13.0, 2.1 * len(names) + 0.6)
        axes = fig.subplots(len(names), 4, squeeze=False)
        for f in range(len(names)):
            ik = _pair(log, f)
            for q, unit in ((0, "m/s$^2$"), (1, "rad/s$^2$")):
                for c, sel in ((2 * q, slice(None)), (2 * q + 1, m)):
                    ax = axes[f, c]
                    ax.plot(
                        t[sel], d[sel, f, q], color="#d62728", lw=1.0, label=f"$d_{{{ik},{q + 1}}}$"
                    )
                    ax.plot(
                        t[sel],
                        dh[sel, f, q],
                        color="#1f77b4",
                        ls="--",
                        lw=1.2,
                        label=f"$\\hat d_{{{ik},{q + 1}}}$",
                    )
                    ax.set_xlim(t[sel][0], t[-1])
                axes[f, 2 * q].set_ylabel(
                    f"$d_{{{ik},{q + 1}}}$, $\\hat d_{{{ik},{q + 1}}}$ [{unit}]"
                )
                axes[f, 2 * q].legend(loc="upper right")
                value = float(ratios[f"d_ratio_{q + 1}"][f])
                _note(
                    axes[f, 2 * q + 1],
                    [f"d ratio {q + 1} = RMS(d^-d)/RMS(d)", f"= {value:.2f} (0: tracks, 1: none)"],
                )
        for c, title in enumerate(("whole run", "second half", "whole run", "second half")):
            axes[0, c].set_title(title)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        fig.suptitle(
            f"{_label(str(log.controller))}: d of eq. (8) and the fuzzy estimate d^ (eq. 13)"
        )
        return _save(fig, path, note)


def formation_shape_figure(
    log: SimulationLog, path: Path | str, *, snapshots: int = 6, note: str | None = None
) -> Path:
    """The formation's shape at ``snapshots`` instants, in the team leader's frame (its
    centre at the origin, its heading along +x): every robot as an oriented disc, the links
    to each follower's own leader, and, as crosses, where each follower's castor point
    should be, ``l^d [cos(psi^d), sin(psi^d)]`` in its leader's frame (eq. 4-6:
    ``p_i + l^d [cos, sin](theta_i + psi^d)``). Where a trajectory over a long path hides
    the shape, this shows whether it is held."""
    t, q, r = log.t, log.q, log.radius
    lead = log.leader_index.tolist()
    ids = log.robot_ids.tolist()
    times = np.linspace(t[0], t[-1], max(snapshots, 1))
    idx = [int(np.searchsorted(t, x).clip(0, t.size - 1)) for x in times]

    def frame(k: int) -> tuple[np.ndarray, np.ndarray]:
        """Poses and desired castor points at sample ``k`` in the leader's frame."""
        x0, y0, th0 = q[k, 0]
        c, s_ = math.cos(th0), math.sin(th0)
        rot = np.array([[c, s_], [-s_, c]])
        xy = (q[k, :, :2] - (x0, y0)) @ rot.T
        th = q[k, :, 2] - th0
        want = []
        for f, li in enumerate(lead):
            ld, psid = log.desired[f]
            ang = q[k, li, 2] + psid
            p = q[k, li, :2] + ld * np.array([math.cos(ang), math.sin(ang)])
            want.append((p - (x0, y0)) @ rot.T)
        return np.column_stack([xy, th]), np.array(want).reshape(-1, 2)

    frames = [frame(k) for k in idx]
    pts = np.concatenate([np.concatenate([a[:, :2], b]) for a, b in frames])
    half = float(np.abs(pts).max()) + 2.5 * r
    with matplotlib.rc_context(_STYLE):
        cols = min(len(idx), 6)
        rows = math.ceil(len(idx) / cols)
        fig = _new(2.3 * cols + 0.4, 2.5 * rows + 0.5)
        axes = fig.subplots(rows, cols, squeeze=False)
        for n, (k, (poses, want)) in enumerate(zip(idx, frames, strict=True)):
            ax = axes[n // cols, n % cols]
            for f, li in enumerate(lead):
                a, b = poses[li], poses[f + 1]
                ax.plot([a[0], b[0]], [a[1], b[1]], "k--", lw=0.7)
                ax.plot(*want[f], marker="x", color="k", ms=5, mew=1.0)
            for m_, (x, y, th) in enumerate(poses):
                c = ROBOT_COLOURS[m_ % len(ROBOT_COLOURS)]
                ax.add_patch(Circle((x, y), r, fill=False, ec=c, lw=1.3))
                ax.plot([x, x + r * math.cos(th)], [y, y + r * math.sin(th)], color=c, lw=1.3)
                ax.text(x, y - 1.6 * r, str(ids[m_]), ha="center", va="top", fontsize=6, color=c)
            ax.set_xlim(-half, half)
            ax.set_ylim(-half, half)
            ax.set_aspect("equal")
            ax.set_title(f"t = {t[k]:.1f} s")
            if n % cols == 0:
                ax.set_ylabel("y' [m] (leader's frame)")
            if n // cols == rows - 1:
                ax.set_xlabel("x' [m]")
        for n in range(len(idx), rows * cols):
            axes[n // cols, n % cols].set_axis_off()
        ctl = _label(str(log.controller)) if log.controller else ""
        fig.suptitle(
            f"Formation shape in leader {ids[0]}'s frame ({ctl}); x: desired castor points"
        )
        return _save(fig, path, note)


#: The figures of :func:`render_all`, in order: ``(name, function, one log)``; ``one log``:
#: drawn from the ``ra-smc`` log (else the first), the others overlay every controller.
FIGURES: tuple[tuple[str, Any, bool], ...] = (
    ("trajectory", trajectory_figure, True),
    ("formation_shape", formation_shape_figure, True),
    ("formation_states", formation_states_figure, False),
    ("controls", controls_figure, False),
    ("sliding_surfaces", sliding_surfaces_figure, False),
    ("compensator", compensator_figure, True),
)


def render_all(
    logs: Mapping[str, SimulationLog],
    outdir: Path | str,
    *,
    prefix: str = "scenario",
    snapshots: int = 6,
    note: str | None = None,
    only: tuple[str, ...] | None = None,
) -> list[Path]:
    """Every figure of one scenario (:data:`FIGURES`; ``only``: those named) into
    ``outdir/<prefix>_<figure>.png``; ``note`` (the model of the runs,
    :attr:`runtime.model.facts.ModelFacts.title`) in each one's corner.

    The trajectory, formation-shape and compensator figures use the ``ra-smc`` log when
    present (else the first); the others overlay every controller.
    """
    if not logs:
        raise ValueError("no logs to plot")
    unknown = sorted(set(only or ()) - {name for name, _, _ in FIGURES})
    if unknown:
        raise ValueError(f"no figure named {', '.join(unknown)}")
    outdir = Path(outdir)
    main = logs.get("ra-smc", next(iter(logs.values())))
    paths = []
    for name, draw, one in FIGURES:
        if only is not None and name not in only:
            continue
        path = outdir / f"{prefix}_{name}.png"
        if name == "trajectory":
            paths.append(draw(main, path, snapshots=snapshots, note=note))
        else:
            paths.append(draw(main if one else logs, path, note=note))
    return paths


def long_horizon_figure(
    logs: Mapping[str, Mapping[str, SimulationLog]], path: Path | str, window: float
) -> Path:
    """The long horizon of one scenario: a column per remedy (``{remedy: {controller:
    log}}``), rows: the RMS of ``e_l`` and of ``e_psi`` over consecutive windows of
    ``window`` s (log scale), ``||Theta_q||`` of every follower and ``v_perp`` of every
    robot against time; colour per controller."""
    from runtime.results.metrics import formation_error, windowed_rms

    names = list(logs)
    with matplotlib.rc_context(_STYLE):
        fig = _new(4.0 * len(names) + 1.0, 9.0)
        axes = fig.subplots(4, len(names), squeeze=False, sharex="col")
        for c, remedy in enumerate(names):
            axes[0, c].set_title(remedy)
            for j, (name, log) in enumerate(logs[remedy].items()):
                col = _colour(name, j)
                if log.n_samples < 2:
                    continue
                e = formation_error(log.l, log.psi, log.desired)
                starts, r_l = windowed_rms(log.t, e[..., 0], window)
                _, r_psi = windowed_rms(log.t, e[..., 1], window)
                for f in range(log.n_followers):
                    lab = _label(name) if f == 0 else None
                    if starts.size:
                        axes[0, c].step(starts, r_l[:, f], where="post", color=col, label=lab)
                        axes[1, c].step(starts, r_psi[:, f], where="post", color=col)
                    for q in range(2):
                        axes[2, c].plot(
                            log.t, log.theta_norm[:, f, q], color=col, ls=("-", "--")[q], lw=0.7
                        )
                for k in range(log.n_robots):
                    axes[3, c].plot(log.t, log.v_perp[:, k], color=col, lw=0.5)
            axes[0, c].set_yscale("log")
            axes[1, c].set_yscale("log")
            axes[3, c].set_xlabel("t [s]")
        axes[0, 0].set_ylabel(f"RMS $e_l$ per {window:g} s [m]")
        axes[1, 0].set_ylabel(f"RMS $e_\\psi$ per {window:g} s [rad]")
        axes[2, 0].set_ylabel("$\\|\\Theta_q\\|$ (q = 1 solid, 2 dashed)")
        axes[3, 0].set_ylabel("$v_\\perp$ [m/s]")
        if any(ax.get_legend_handles_labels()[0] for ax in axes[0]):
            axes[0, 0].legend(loc="best")
        return _save(fig, path)

"""PNG figures in the style of the paper's Fig. 5-12, rendered without a display.

Input is a :class:`runtime.log.SimulationLog` (its ``radius`` sizes the robots'
discs). Comparisons take a mapping ``{controller name: log}`` whose logs share
the scenario (same followers, same time grid not required).

Figures (each function writes one PNG and returns its path):

- :func:`trajectory_figure`        Fig. 5, 10, 11, 12: paths, robots as oriented discs
  at ``snapshots`` instants, dashed formation links (follower to its leader) at those
  instants, squares at the start positions.
- :func:`formation_states_figure`  Fig. 6: ``l`` and ``psi`` of every follower vs time
  for each controller, with the desired values dashed. ``psi`` is drawn as
  ``psi^d + wrap(psi - psi^d)`` so that a desired angle of ``pi`` (pentagon
  follower 3) does not show the (-pi, pi] wrap as a jump.
- :func:`controls_figure`          Fig. 7: ``alpha`` and ``beta`` of every follower.
- :func:`sliding_surfaces_figure`  Fig. 8: ``s_1``, ``s_2`` vs time and the 3-D
  trajectory ``(t, s_1, s_2)``.
- :func:`compensator_figure`       Fig. 9: ``d`` and ``d_hat`` per component.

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
from runtime.log import SimulationLog

#: Colours per robot (index 0 the leader) and per controller.
ROBOT_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
CONTROLLER_COLOURS = {"ra-smc": "#1f77b4", "smc": "#d62728", "ra-smc-sat": "#2ca02c"}
_FALLBACK = ("#9467bd", "#ff7f0e", "#8c564b", "#17becf")
#: Labels used in legends (the paper's names).
CONTROLLER_LABELS = {"ra-smc": "R-A SMC", "smc": "SMC", "ra-smc-sat": "R-A SMC (sat)"}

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


def _colour(name: str, j: int) -> str:
    return CONTROLLER_COLOURS.get(name, _FALLBACK[j % len(_FALLBACK)])


def _label(name: str) -> str:
    return CONTROLLER_LABELS.get(name, name)


def _save(fig: Figure, path: Path | str) -> Path:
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
        return _save(fig, path)


def formation_states_figure(logs: Mapping[str, SimulationLog], path: Path | str) -> Path:
    """Fig. 6: ``l_1k`` and ``psi_1k`` vs time for every controller, desired dashed."""
    first = next(iter(logs.values()))
    names = _follower_names(first)
    desired = first.desired
    with matplotlib.rc_context(_STYLE):
        fig = _new(8.0, 2.0 * len(names) + 0.5)
        axes = fig.subplots(len(names), 2, squeeze=False)
        for j, (name, log) in enumerate(logs.items()):
            t, l, psi = log.t, log.l, log.psi
            for f in range(len(names)):
                c = _colour(name, j)
                axes[f, 0].plot(t, l[:, f], color=c, label=_label(name))
                shown = desired[f, 1] + wrap_angle(psi[:, f] - desired[f, 1])
                axes[f, 1].plot(t, shown, color=c, label=_label(name))
        t = first.t
        for f, n in enumerate(names):
            axes[f, 0].axhline(desired[f, 0], color="k", ls="--", lw=0.8, label="desired")
            axes[f, 1].axhline(desired[f, 1], color="k", ls="--", lw=0.8, label="desired")
            axes[f, 0].set_ylabel(f"$l_{{1{n}}}$ [m]")
            axes[f, 1].set_ylabel(f"$\\psi_{{1{n}}}$ [rad]")
            for ax in axes[f]:
                ax.set_xlim(t[0], t[-1])
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        axes[0, 0].legend(loc="best")
        return _save(fig, path)


def controls_figure(logs: Mapping[str, SimulationLog], path: Path | str) -> Path:
    """Fig. 7: ``alpha_k`` and ``beta_k`` of every follower for every controller."""
    first = next(iter(logs.values()))
    names = _follower_names(first)
    with matplotlib.rc_context(_STYLE):
        fig = _new(8.0, 2.0 * len(names) + 0.5)
        axes = fig.subplots(len(names), 2, squeeze=False)
        for j, (name, log) in enumerate(logs.items()):
            t, u = log.t, log.u
            for f in range(len(names)):
                for q in range(2):
                    axes[f, q].plot(t, u[:, f, q], color=_colour(name, j), label=_label(name))
        for f, n in enumerate(names):
            axes[f, 0].set_ylabel(f"$\\alpha_{{{n}}}$ [m/s$^2$]")
            axes[f, 1].set_ylabel(f"$\\beta_{{{n}}}$ [rad/s$^2$]")
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        axes[0, 0].legend(loc="best")
        return _save(fig, path)


def sliding_surfaces_figure(logs: Mapping[str, SimulationLog], path: Path | str) -> Path:
    """Fig. 8: ``s_1k,1``, ``s_1k,2`` vs time and the 3-D curve ``(t, s_1, s_2)``."""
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
        for j, (name, log) in enumerate(logs.items()):
            t, s = log.t, log.s
            c = _colour(name, j)
            for f in range(len(names)):
                axes[f][0].plot(t, s[:, f, 0], color=c, label=_label(name))
                axes[f][1].plot(t, s[:, f, 1], color=c, label=_label(name))
                axes[f][2].plot(t, s[:, f, 0], s[:, f, 1], color=c, label=_label(name))
        for f, n in enumerate(names):
            axes[f][0].set_ylabel(f"$s_{{1{n},1}}$")
            axes[f][1].set_ylabel(f"$s_{{1{n},2}}$")
            ax3 = axes[f][2]
            assert isinstance(ax3, Axes3D)  # projection="3d" above
            ax3.set_box_aspect(None, zoom=0.85)
            ax3.set_xlabel("t [s]")
            ax3.set_ylabel(f"$s_{{1{n},1}}$")
            ax3.set_zlabel(f"$s_{{1{n},2}}$")
        for ax in axes[-1][:2]:
            ax.set_xlabel("t [s]")
        axes[0][0].legend(loc="best")
        return _save(fig, path)


def compensator_figure(log: SimulationLog, path: Path | str) -> Path:
    """Fig. 9: the uncertainty ``d_1k`` and the FIS output ``d_hat_1k``, per component."""
    names = _follower_names(log)
    with matplotlib.rc_context(_STYLE):
        t, d, dh = log.t, log.d, log.d_hat
        fig = _new(8.0, 2.0 * len(names) + 0.5)
        axes = fig.subplots(len(names), 2, squeeze=False)
        for f, n in enumerate(names):
            for q in range(2):
                ax = axes[f, q]
                ax.plot(t, d[:, f, q], color="#d62728", label=f"$d_{{1{n},{q + 1}}}$")
                ax.plot(
                    t, dh[:, f, q], color="#1f77b4", ls="--", label=f"$\\hat d_{{1{n},{q + 1}}}$"
                )
                ax.legend(loc="upper right")
                ax.set_xlim(t[0], t[-1])
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        return _save(fig, path)


def render_all(
    logs: Mapping[str, SimulationLog],
    outdir: Path | str,
    *,
    prefix: str = "scenario",
    snapshots: int = 6,
) -> list[Path]:
    """Every figure of one scenario into ``outdir/<prefix>_<figure>.png``.

    The trajectory and compensator figures use the ``ra-smc`` log when present
    (else the first); the others overlay every controller.
    """
    if not logs:
        raise ValueError("no logs to plot")
    outdir = Path(outdir)
    main = logs.get("ra-smc", next(iter(logs.values())))
    return [
        trajectory_figure(main, outdir / f"{prefix}_trajectory.png", snapshots=snapshots),
        formation_states_figure(logs, outdir / f"{prefix}_formation_states.png"),
        controls_figure(logs, outdir / f"{prefix}_controls.png"),
        sliding_surfaces_figure(logs, outdir / f"{prefix}_sliding_surfaces.png"),
        compensator_figure(main, outdir / f"{prefix}_compensator.png"),
    ]


def long_horizon_figure(
    logs: Mapping[str, Mapping[str, SimulationLog]], path: Path | str, window: float
) -> Path:
    """The long horizon of one scenario: a column per remedy (``{remedy: {controller:
    log}}``), rows: the RMS of ``e_l`` and of ``e_psi`` over consecutive windows of
    ``window`` s (log scale), ``||Theta_q||`` of every follower and ``v_perp`` of every
    robot against time; colour per controller."""
    from runtime.metrics import formation_error, windowed_rms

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

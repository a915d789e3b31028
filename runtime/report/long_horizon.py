"""The long horizon: the paper's four scenarios for an hour, with and without remedies.

The paper simulates 20 s. Over an hour at the paper's settings (eq. 30, 31, its
gains) the formations fail: eq. (3) leaves the lateral velocity
``v_perp = -xdot sin theta + ydot cos theta`` an undamped integrator of the
disturbance ``pi`` (``derive/lateral_slip.py``), so ``v_perp`` wanders until a
follower reaches ``l <= r`` or the relative heading drifts. Each :class:`Remedy`
is a row of data: the model it runs (``paper-damped``: lateral damping
``c = 10 1/s``) and the ``[controller]`` keys it sets (the hook for adaptation
laws: a remedy with ``controller = (("<key>", <value>), ...)`` is run through
:meth:`runtime.control.sliding_mode.ControllerConfig.from_mapping`).

Every run uses the C backend (the same numbers as the Python backend),
:data:`DURATION` s, a sample every :data:`LOG_EVERY` periods (the stop checks still
see every period) and a speed limit of :data:`SPEED_LIMIT` (above every robot's
peak speed in the paper's 20 s runs, 8.3 m/s), so a runaway robot ends its run.
Per run the summary holds how it ended, the windowed RMS of ``e_l``, ``e_psi``
(:func:`runtime.results.metrics.windowed_metrics`, 60 s windows), the RMS over the last
:data:`LAST_WINDOW` s of the logged part and over :data:`EARLY_WINDOW` (the second
half of the paper's 20 s), peak ``|v_perp|`` per robot and the final ``||Theta||``.
The logs themselves are not written (tens of MB per run); the figures are.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from runtime.control.sliding_mode import ControllerConfig
from runtime.model.loader import load_model
from runtime.results.metrics import formation_error, rms_between, windowed_metrics
from runtime.scenario.spec import Scenario, load_scenario
from runtime.sim.simulate import Run, simulate
from runtime.team.log import SimulationLog

#: Simulated time of every run [s].
DURATION = 3600.0
#: Periods per logged sample (0.1 s at the paper's 1 kHz).
LOG_EVERY = 100
#: The speed limit of the runs [m/s].
SPEED_LIMIT = 20.0
#: Window of the windowed RMS [s].
WINDOW = 60.0
#: The last part of a run whose RMS is reported [s].
LAST_WINDOW = 600.0
#: The early window the last one is compared with [s] (the paper's second half).
EARLY_WINDOW = (10.0, 20.0)
#: Controllers run per remedy.
CONTROLLERS = ("ra-smc", "smc")


@dataclass(frozen=True)
class Remedy:
    """One column of the long-horizon section: a name, the model run, what it is, and the
    ``[controller]`` keys it sets (empty: the scenario's)."""

    name: str
    model: str
    what: str
    controller: tuple[tuple[str, object], ...] = ()


#: The remedies compared, first the paper's settings.
REMEDIES: tuple[Remedy, ...] = (
    Remedy("paper", "paper", "the paper's settings (eq. 3 as printed)"),
    Remedy("paper-damped", "paper-damped", "lateral damping c = 10 1/s (model paper-damped)"),
    Remedy(
        "damped-projection",
        "paper-damped",
        "lateral damping and the projection of eq. (21) onto |Theta_q| <= 50 (docs/adaptation.md)",
        controller=(("adaptation", {"law": "projection", "bound": 50.0}),),
    ),
    Remedy(
        "damped-sigma",
        "paper-damped",
        "lateral damping and the sigma-modification of eq. (21), sigma = 0.1 1/s "
        "(docs/adaptation.md)",
        controller=(("adaptation", {"law": "sigma", "sigma": 0.1}),),
    ),
)


def remedy_scenario(name: str, remedy: Remedy) -> Scenario:
    """The paper scenario ``name`` for the long horizon under ``remedy``."""
    sc = dataclasses.replace(
        load_scenario(name), duration=DURATION, model=remedy.model, speed_limit=SPEED_LIMIT
    )
    if remedy.controller:
        cfg = ControllerConfig.from_mapping(
            dict(remedy.controller), source=f"remedy {remedy.name}", prefix="controller"
        )
        sc = dataclasses.replace(sc, controller=cfg)
    return sc


def run_summary(run: Run) -> dict:
    """The JSON summary of one long run (module docstring)."""
    log = run.log
    e = formation_error(log.l, log.psi, log.desired)
    t_end = float(log.t[-1]) if log.n_samples else 0.0

    def between(a: float, b: float, j: int) -> list[float]:
        return rms_between(log.t, e[..., j], a, b, closed=True).tolist() if log.n_samples else []

    return {
        "completed": run.completed,
        "stop": run.stop.to_json() if run.stop else None,
        "simulated_time": t_end,
        "seconds": round(run.seconds, 3),
        "followers": log.follower_ids.tolist(),
        "last_window": [max(t_end - LAST_WINDOW, 0.0), t_end],
        "rms_l_last": between(t_end - LAST_WINDOW, t_end, 0),
        "rms_psi_last": between(t_end - LAST_WINDOW, t_end, 1),
        "rms_l_early": between(*EARLY_WINDOW, 0),
        "rms_psi_early": between(*EARLY_WINDOW, 1),
        "peak_v_perp": np.max(np.abs(log.v_perp), axis=0).tolist() if log.n_samples else [],
        "final_theta_norm": log.theta_norm[-1].tolist() if log.n_samples else [],
        "windowed": windowed_metrics(log, WINDOW) if log.n_samples > 1 else None,
    }


def run_long_horizon(
    names: tuple[str, ...],
    out: Path,
    *,
    remedies: tuple[Remedy, ...] = REMEDIES,
    progress: bool = False,
) -> dict:
    """Every scenario of ``names`` x remedy x :data:`CONTROLLERS` for :data:`DURATION` s on
    the C backend; figures into ``out``; returns ``{scenario: {remedy: {controller:
    summary}}}`` (also written to ``out/metrics.json`` by the caller)."""
    out.mkdir(parents=True, exist_ok=True)
    result: dict = {}
    for name in names:
        logs: dict[str, dict[str, SimulationLog]] = {}
        result[name] = {}
        for remedy in remedies:
            sc = remedy_scenario(name, remedy)
            funcs = load_model(sc.model).model_functions
            logs[remedy.name], result[name][remedy.name] = {}, {}
            for v in CONTROLLERS:
                run = simulate(sc, v, funcs, backend="c", log_every=LOG_EVERY, progress=progress)
                if run.interrupted:
                    raise KeyboardInterrupt
                logs[remedy.name][v] = run.log
                result[name][remedy.name][v] = run_summary(run)
        from runtime.results import figures  # matplotlib, only when drawing

        figures.long_horizon_figure(logs, out / f"{name}_long_horizon.png", WINDOW)
    return result

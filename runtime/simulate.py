"""The scenario runner: a team of robots under one controller variant, logged.

Robots start at rest at the scenario's poses; Theta starts at zero (eq. 13);
``Delta`` is drawn per eq. (30) from the scenario's seed (the same draws for
every controller of a comparison). The loop advances in chunks of ``K``
controller periods (:func:`runtime.step.chunk_function`); after each chunk the
log is checked, and a non-finite state or a follower reaching ``l <= r``
(where G is singular, Remark 4) stops the run with the reason, the time and
the follower, keeping the log of the periods before (the controller refuses
the period where ``l <= r``: the exported ``fsmc_step`` returns
``FSMC_ERR_TOO_CLOSE``, and the C backend stops there too).

The log layout is the one of :mod:`runtime.metrics`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.disturbances import DeltaSpec
from runtime.model_functions import ModelFunctions, load_model_functions
from runtime.outcome import Problem, Stop, first_bad, stop_of
from runtime.progress import Progress
from runtime.scenario import Scenario
from runtime.step import (
    LOG_ROWS,
    chunk_function,
    layout,
    team_plant_function,
    team_step_function,
)

DEFAULT_CHUNK = 100
BACKENDS = ("python", "c")


@dataclass
class Run:
    """One simulated run: its log (runtime.metrics layout), how it ended, its cost."""

    scenario: str
    controller: str
    log: dict
    stop: Stop | None
    seconds: float
    delta: np.ndarray  # (N, 2) the drawn parameter variations

    @property
    def completed(self) -> bool:
        return self.stop is None


def with_overrides(
    scenario: Scenario,
    *,
    duration: float | None = None,
    dt: float | None = None,
    seed: int | None = None,
) -> Scenario:
    """The scenario with the command line's ``--duration``, ``--dt``, ``--seed`` applied."""
    changes: dict = {}
    if duration is not None:
        if not duration > 0:
            raise FormationError(f"--duration must be > 0, got {duration}")
        changes["duration"] = float(duration)
    if dt is not None:
        if not dt > 0:
            raise FormationError(f"--dt must be > 0, got {dt}")
        ratio = scenario.controller_period / dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise FormationError(
                f"--dt {dt}: the controller period {scenario.controller_period} s must be a "
                "whole multiple of the plant step"
            )
        changes["dt"] = float(dt)
    if seed is not None:
        if seed < 0:
            raise FormationError(f"--seed must be >= 0, got {seed}")
        d = scenario.delta
        changes["delta"] = DeltaSpec(d.low, d.high, int(seed))
    return dataclasses.replace(scenario, **changes) if changes else scenario


def initial_state(scenario: Scenario) -> np.ndarray:
    """``X0`` (6 x N): the scenario's poses, at rest."""
    poses = scenario.initial_poses()
    return np.vstack([poses.T, np.zeros((3, poses.shape[0]))])


def _keep(store: dict[str, np.ndarray], rows: dict[str, np.ndarray], first: int, count: int,
          every: int) -> None:
    """Copy periods ``first .. first + count - 1`` of a chunk into the (decimated) log."""
    periods = np.arange(first, first + count)
    sel = periods[periods % every == 0]
    for n, arr in store.items():
        arr[:, sel // every] = rows[n][:, sel - first]


def _run_python(
    step: ca.Function, scenario: Scenario, n_periods: int, chunk: int,
    X: np.ndarray, ref: np.ndarray, Theta: np.ndarray, store: dict[str, np.ndarray],
    bar: Progress | None, every: int,
) -> tuple[int, Problem | None]:
    """The CasADi VM loop: chunks of ``chunk`` periods; returns (periods run, problem)."""
    T = scenario.controller_period
    K = max(1, min(chunk, n_periods))
    chunks = {K: chunk_function(step, K, T)}
    names = list(store)
    done = 0
    while done < n_periods:
        k = min(K, n_periods - done)
        if k not in chunks:
            chunks[k] = chunk_function(step, k, T)
        out = chunks[k](done, X, ref, Theta)
        rows = {n: np.array(out[3 + j]) for j, n in enumerate(names)}
        bad = first_bad(rows, scenario.radius)
        if bad is not None:  # the log keeps the periods before the bad one
            j, kind, f = bad
            _keep(store, rows, done, j, every)
            l_val = float(rows["l"][f, j]) if kind == "close" else None
            return done + j, Problem(done + j, kind, f, l_val)
        _keep(store, rows, done, k, every)
        X, ref, Theta = (np.array(out[i]) for i in range(3))
        done += k
        if not np.all(np.isfinite(X)):
            return done, Problem(done, "nonfinite", None)
        if bar:
            bar.update(done)
    return done, None


def simulate(
    scenario: Scenario,
    variant: str,
    funcs: ModelFunctions | None = None,
    *,
    chunk: int = DEFAULT_CHUNK,
    progress: bool = True,
    backend: str = "python",
    log_every: int = 1,
) -> Run:
    """Run ``scenario`` under controller ``variant`` and return the logged :class:`Run`.

    ``backend="python"`` evaluates the team step in CasADi's virtual machine;
    ``backend="c"`` runs the whole loop in C: the exported controller
    (``fsmc_step``) and the same plant Function (:mod:`runtime.c_backend`), the
    same numbers bit for bit. ``log_every = k`` keeps every k-th
    period in the log (large teams); the stop checks still see every period.
    """
    if int(log_every) != log_every or log_every < 1:
        raise FormationError(f"log_every must be a whole number >= 1, got {log_every}")
    every = int(log_every)
    if backend not in BACKENDS:
        raise FormationError(f"unknown backend {backend!r} (choose from {', '.join(BACKENDS)})")
    funcs = funcs or load_model_functions(scenario.model)
    cfg = scenario.controller.with_variant(variant)
    lay = layout(scenario)
    N, F = lay.n_robots, lay.n_followers
    T = scenario.controller_period
    n_periods = max(int(round(scenario.duration / T)), 1)
    every = min(every, n_periods)  # keeps period 0 only either way; fits the C long long
    delta = scenario.draw_delta()
    X = initial_state(scenario)
    ref = np.array(scenario.leader.pose, dtype=float)
    n_rows = -(-n_periods // every)
    rows = {**{n: k * F for n, k in LOG_ROWS.items()}, "u_leader": 2, "X_log": 6 * N}
    # (rows, periods) views of period-major arrays: the C backend writes a period's rows
    # contiguously, straight into them
    store = {n: np.zeros((n_rows, k)).T for n, k in rows.items()}
    bar = Progress(n_periods, f"{scenario.name} {variant}") if progress else None
    start = time.perf_counter()
    if backend == "c":
        from runtime import c_backend  # compiles on first use

        plant = team_plant_function(scenario, funcs, delta)
        done, problem = c_backend.run(
            scenario, variant, funcs, plant, n_periods, X, ref, store, every
        )
    else:
        step = team_step_function(scenario, cfg, funcs, delta)
        Theta = np.zeros((lay.n_rules, 2 * F))
        done, problem = _run_python(
            step, scenario, n_periods, chunk, X, ref, Theta, store, bar, every
        )
    if bar:
        bar.close()
    seconds = time.perf_counter() - start
    stop = stop_of(problem, scenario) if problem is not None else None
    logged = -(-done // every)
    log = _log(scenario, variant, {n: a[:, :logged] for n, a in store.items()}, N, F, T * every)
    return Run(scenario.name, variant, log, stop, seconds, delta)


def _log(
    scenario: Scenario, variant: str, rows: dict[str, np.ndarray], N: int, F: int, T: float
) -> dict:
    n = rows["l"].shape[1]
    X = rows["X_log"].T.reshape(n, N, 6)
    return {
        "t": np.arange(n) * T,
        "robot_ids": np.array(scenario.robot_ids),
        "q": X[:, :, 0:3].copy(),
        "dq": X[:, :, 3:6].copy(),
        "follower_ids": np.array(scenario.follower_ids),
        "leader_index": np.array(layout(scenario).leader_index),
        "desired": scenario.desired(),
        "l": rows["l"].T.copy(),
        "psi": rows["psi"].T.copy(),
        "s": rows["s"].T.reshape(n, F, 2),
        "u": rows["u"].T.reshape(n, F, 2),
        "d": rows["d"].T.reshape(n, F, 2),
        "d_hat": rows["d_hat"].T.reshape(n, F, 2),
        "u_leader": rows["u_leader"].T.copy(),
        "controller": variant,
        "scenario": scenario.name,
        "radius": scenario.radius,
    }


__all__ = ["Run", "Stop", "initial_state", "simulate", "with_overrides"]

"""The scenario runner: a team of robots under one controller variant, logged.

Robots start at rest at the scenario's poses; Theta starts at zero (eq. 13);
``Delta`` is drawn per eq. (30) from the scenario's seed (the same draws for
every controller of a comparison). The loop advances in chunks of ``K``
controller periods (:func:`runtime.step.chunk_function`); after each chunk the
log is checked, and a non-finite state or a follower reaching ``l <= r``
(where G is singular, Remark 4) stops the run with the reason, the time and
the follower, keeping the log of the periods before; so does a robot faster than
the scenario's ``speed_limit``, and Ctrl-C (reason
``"interrupted"``, in both backends) (the controller refuses
the period where ``l <= r``: the exported ``fsmc_step`` returns
``FSMC_ERR_TOO_CLOSE``, and the C backend stops there too).

The log is a :class:`runtime.log.SimulationLog`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.disturbances import DeltaSpec
from runtime.imperfections import Streams
from runtime.log import SimulationLog, row_buffers, row_counts
from runtime.model_functions import ModelFunctions, load_model_functions
from runtime.outcome import (
    INTERRUPTED,
    NONFINITE,
    Problem,
    Stop,
    stop_of,
)
from runtime.progress import Progress
from runtime.scenario import Scenario
from runtime.step import (
    CONSTANTS,
    STATE,
    chunk_function,
    initial_step_state,
    pack,
    robot_parameters,
    run_constants,
    split_logs,
    team_layout,
    team_plant_function,
    team_step_function,
    unpack,
)
from runtime.team import (
    check_c_team,
    chunk_problem,
    load_team_models,
    runs_on_paper_team,
    scheme_team_plant_function,
    scheme_team_step_function,
    with_model,
)

DEFAULT_CHUNK = 100
BACKENDS = ("python", "c", "pil")
#: Team plants built in this process (:func:`plant_of`), at most :data:`PLANTS_KEPT`.
_plants: dict[tuple, ca.Function] = {}
PLANTS_KEPT = 16


def plant_of(scenario: Scenario, funcs: ModelFunctions) -> ca.Function:
    """:func:`runtime.step.team_plant_function` of ``scenario``, built once per process for
    each model, team layout, timing and leader reference: the draws of a campaign share
    one plant (and the C backend's cache key of it). ``funcs`` is a key by identity (its
    CasADi Functions hash and compare as objects)."""
    lay = team_layout(scenario)
    key = (
        funcs,
        (lay.n_robots, lay.n_followers, lay.leader_index),
        scenario.controller_period,
        scenario.dt,
        scenario.controller_every,
        scenario.leader.reference,
        scenario.leader_controller,
    )
    if key not in _plants:
        if len(_plants) >= PLANTS_KEPT:
            _plants.pop(next(iter(_plants)))
        _plants[key] = team_plant_function(scenario, funcs)
    return _plants[key]


#: Most RK4 steps of the plant per controller period (``T / dt``; the plant Function
#: unrolls them).
MAX_SUBSTEPS = 10_000
#: Most controller periods of a run (2**53: every count below is a float exactly).
MAX_PERIODS = float(2**53)


def n_periods_of(scenario: Scenario) -> int:
    """Controller periods of the run: ``duration / T`` rounded, at least one (a count
    beyond any float's integer, e.g. ``--duration 1e308``, is refused in one line)."""
    periods = scenario.duration / scenario.controller_period
    if not math.isfinite(periods) or periods > MAX_PERIODS:
        raise FormationError(
            f"scenario {scenario.name!r}: duration {scenario.duration:g} s is "
            f"{periods:.3g} controller periods of {scenario.controller_period:g} s; "
            f"at most {MAX_PERIODS:.0e}"
        )
    return max(int(round(periods)), 1)


def log_bytes(scenario: Scenario, every: int) -> int:
    """Bytes of the run's log arrays (float64, every ``every``-th period)."""
    n_rows = -(-n_periods_of(scenario) // every)
    lay = team_layout(scenario)
    return 8 * n_rows * sum(row_counts(lay.n_robots, lay.n_followers).values())


def available_memory() -> int:
    """Bytes of memory available now (``MemAvailable``, else the physical memory)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"


def check_resources(scenario: Scenario, every: int) -> None:
    """Refuse, in one line, a run whose numbers cannot be run: a non-finite duration or
    step, more than :data:`MAX_SUBSTEPS` plant steps per period, or a log (and the copy
    the run returns: twice :func:`log_bytes`) larger than the memory available."""
    where = f"scenario {scenario.name!r}"
    for what, value in (
        ("duration", scenario.duration),
        ("dt", scenario.dt),
        ("controller_period", scenario.controller_period),
    ):
        if not 0 < value < math.inf:
            raise FormationError(f"{where}: {what} must be a finite number > 0, got {value}")
    substeps = scenario.controller_period / scenario.dt
    if substeps > MAX_SUBSTEPS:
        raise FormationError(
            f"{where}: dt = {scenario.dt:g} s gives {substeps:.3g} plant steps per controller "
            f"period of {scenario.controller_period:g} s; at most {MAX_SUBSTEPS}"
        )
    need, have = 2 * log_bytes(scenario, every), available_memory()
    if need > have:
        raise FormationError(
            f"{where}: the log of {n_periods_of(scenario)} periods every {every} needs "
            f"{_size(need)} ({need} bytes) of memory, {_size(have)} ({have} bytes) are "
            "available: shorten the duration or keep fewer periods (--log-every)"
        )


@dataclass
class Run:
    """One simulated run: its log, how it ended, its cost."""

    scenario: str
    controller: str
    log: SimulationLog
    stop: Stop | None
    seconds: float

    @property
    def completed(self) -> bool:
        return self.stop is None

    @property
    def delta(self) -> np.ndarray:
        """``(N, 2)`` the drawn parameter variations (eq. 30), as logged."""
        return self.log.delta

    @property
    def interrupted(self) -> bool:
        """Ctrl-C ended the run (its log holds the periods before)."""
        return self.stop is not None and self.stop.reason == INTERRUPTED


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
        if not 0 < duration < math.inf:
            raise FormationError(f"--duration must be a finite number > 0, got {duration}")
        changes["duration"] = float(duration)
    if dt is not None:
        if not 0 < dt < math.inf:
            raise FormationError(f"--dt must be a finite number > 0, got {dt}")
        ratio = scenario.controller_period / dt
        if not ratio <= MAX_SUBSTEPS or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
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


def _keep(
    store: dict[str, np.ndarray], rows: dict[str, np.ndarray], first: int, count: int, every: int
) -> None:
    """Copy periods ``first .. first + count - 1`` of a chunk into the (decimated) log."""
    periods = np.arange(first, first + count)
    sel = periods[periods % every == 0]
    for n, arr in store.items():
        arr[:, sel // every] = rows[n][:, sel - first]


def _chunk_inputs(streams: Streams, start: int, count: int) -> np.ndarray:
    """Column ``k``: period ``start + k``'s noise ``e`` (6 x N, column-major) and arrivals
    (F): the ``W`` of :func:`runtime.step.chunk_function`."""
    e = streams.noise(start, count)  # (count, N, 6): row k is e of period k, column-major
    arrive = streams.arrivals(start, count)
    return np.hstack([e.reshape(count, -1), arrive.astype(float)]).T


def _run_python(
    step: ca.Function,
    scenario: Scenario,
    n_periods: int,
    chunk: int,
    state: dict[str, np.ndarray],
    consts: Mapping[str, np.ndarray | float],
    store: dict[str, np.ndarray],
    bar: Progress | None,
    every: int,
) -> tuple[int, Problem | None]:
    """The CasADi VM loop: chunks of ``chunk`` periods; returns (periods run, problem)."""
    T = scenario.controller_period
    K = max(1, min(chunk, n_periods))
    chunks = {K: chunk_function(step, K, T)}
    streams = scenario.streams()
    S, C = pack(state, STATE), pack(consts, CONSTANTS)
    done = 0
    with _sigint_flag() as interrupted:
        while done < n_periods:
            k = min(K, n_periods - done)
            if k not in chunks:
                chunks[k] = chunk_function(step, k, T)
            S_next, L = chunks[k](done, S, C, _chunk_inputs(streams, done, k))
            L = np.array(L)
            rows = split_logs(L, scenario)
            bad = chunk_problem(rows, scenario)
            if bad is not None:  # the log keeps the periods before the bad one
                _keep(store, rows, done, bad.period, every)
                return done + bad.period, dataclasses.replace(bad, period=done + bad.period)
            _keep(store, rows, done, k, every)
            S = np.array(S_next).ravel()
            done += k
            if not np.all(np.isfinite(unpack(S, step, ("X",))["X"])):
                return done, Problem(done, NONFINITE, None)
            if bar:
                bar.update(done)
            if interrupted():  # Ctrl-C: the periods logged so far are the run
                return done, Problem(done, INTERRUPTED, None)
    return done, None


@contextmanager
def _sigint_flag() -> Iterator[Callable[[], bool]]:
    """Ctrl-C as a flag the loop polls between chunks: a KeyboardInterrupt raised inside
    a CasADi call would surface as a SystemError from deep inside it. Outside the main
    thread (where no signal handler can be set) Ctrl-C is left to the caller."""
    hit: list[bool] = []
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: hit.append(True))
    try:
        yield lambda: bool(hit)
    finally:
        signal.signal(signal.SIGINT, previous)


def simulate(
    scenario: Scenario,
    variant: str,
    funcs: ModelFunctions | None = None,
    *,
    model: str | None = None,
    chunk: int = DEFAULT_CHUNK,
    progress: bool = True,
    backend: str = "python",
    log_every: int = 1,
    target: str | None = None,
    real: str | None = None,
) -> Run:
    """Run ``scenario`` under controller ``variant`` and return the logged :class:`Run`.

    ``backend="python"`` evaluates the team step in CasADi's virtual machine;
    ``backend="c"`` runs the whole loop in C: the exported controller
    (``fsmc_step``) and the same plant Function (:mod:`runtime.c_backend`), the
    same numbers bit for bit; ``backend="pil"`` runs every follower's ``fsmc_step``
    (float) on an emulated Cortex-M4 (:mod:`runtime.pil.backend`: QEMU's
    ``mps2-an386``) and the plant on the host. ``log_every = k`` keeps every k-th
    period in the log (large teams); the stop checks still see every period.
    ``model`` runs the scenario on another l-psi model (e.g. ``"kinematic"``); a team
    of l-l followers or on a first-order model runs on :mod:`runtime.team`.
    ``target`` and ``real`` choose the PIL backend's board (:mod:`runtime.pil.machines`,
    default ``mps2-an386``) and its controller's real type (default float).
    """
    if int(log_every) != log_every or log_every < 1:
        raise FormationError(f"log_every must be a whole number >= 1, got {log_every}")
    every = int(log_every)
    if backend not in BACKENDS:
        raise FormationError(f"unknown backend {backend!r} (choose from {', '.join(BACKENDS)})")
    if backend != "pil" and (target is not None or real is not None):
        raise FormationError("a target board and its real type are for --backend pil only")
    check_resources(scenario, every)
    scenario = with_model(scenario, model)
    # functions given by the caller are an l-psi model of order 2 (ModelFunctions)
    paper_team = (funcs is not None and not scenario.has_ll) or runs_on_paper_team(scenario)
    team = None if paper_team else load_team_models(scenario)
    funcs = None if team else (funcs or load_model_functions(scenario.model))
    cfg = scenario.controller.with_variant(variant)
    lay = team_layout(scenario)
    N, F = lay.n_robots, lay.n_followers
    T = scenario.controller_period
    n_periods = n_periods_of(scenario)
    every = min(every, n_periods)  # keeps period 0 only either way; fits the C long long
    delta = scenario.draw_delta()
    consts = run_constants(scenario, delta)
    P = robot_parameters(scenario, delta)
    X = initial_state(scenario)
    ref = np.array(scenario.leader.pose, dtype=float)
    store = row_buffers(-(-n_periods // every), N, F)
    bar = Progress(n_periods, f"{scenario.name} {variant}") if progress else None
    start = time.perf_counter()
    link_stop: Stop | None = None
    if backend == "pil":
        from runtime.pil import backend as pil  # the controllers on the emulated M4

        if funcs is None:
            raise FormationError(
                f"scenario {scenario.name!r}: the PIL backend runs l-psi teams of "
                "second-order models; use --backend python or c"
            )
        plant = plant_of(scenario, funcs)
        done, problem, link_stop = pil.run(
            scenario, variant, funcs, plant, n_periods, X, ref, store, every, bar, P,
            board=target or pil.DEFAULT, real=real or "float",
        )  # fmt: skip
    elif backend == "c":
        from runtime import c_backend  # compiles on first use

        if team is None:
            assert funcs is not None
            plant = plant_of(scenario, funcs)
            done, problem = c_backend.run(
                scenario, variant, funcs, plant, n_periods, X, ref, store, every, bar, P
            )
        else:
            check_c_team(scenario, team)
            plant = scheme_team_plant_function(scenario, team)
            done, problem = c_backend.run(
                scenario, variant, team.lpsi, plant, n_periods, X, ref, store, every, bar, P,
                team.ll,
            )  # fmt: skip
    else:
        if funcs is None:
            assert team is not None  # funcs is loaded whenever team is not
            step = scheme_team_step_function(scenario, cfg, team)
        else:
            step = team_step_function(scenario, cfg, funcs)
        done, problem = _run_python(
            step, scenario, n_periods, chunk, initial_step_state(scenario, X), consts, store,
            bar, every,
        )  # fmt: skip
    if bar:
        bar.close()
    seconds = time.perf_counter() - start
    stop = link_stop or (stop_of(problem, scenario) if problem is not None else None)
    logged = -(-done // every)
    log = SimulationLog.from_rows(
        {n: a[:, :logged] for n, a in store.items()},
        period=T * every,
        robot_ids=scenario.robot_ids,
        follower_ids=scenario.follower_ids,
        leader_index=lay.leader_index,
        desired=scenario.desired(),
        controller=variant,
        scenario=scenario.name,
        radius=scenario.radius,
        delta=delta,
        lost=scenario.streams().lost_count(done)[::every],
    )
    return Run(scenario.name, variant, log, stop, seconds)


__all__ = ["Run", "Stop", "initial_state", "simulate", "with_overrides"]

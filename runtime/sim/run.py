"""The runner: a plan on its backend, with progress, Ctrl-C and the stop reason handled once.

:func:`execute` gives the plan's backend (:mod:`runtime.sim.registry`) a
:class:`~runtime.sim.recording.Recording`, with Ctrl-C turned into a flag the backend
polls between its calls (a KeyboardInterrupt raised inside a CasADi or C call would
surface from deep inside it; outside the main thread, where no signal handler can be
set, Ctrl-C is left to the caller), and turns the backend's
:class:`~runtime.sim.recording.Ending` into a :class:`Run`: the log of the periods run
(:class:`runtime.team.log.SimulationLog`) and the reason it stopped
(:func:`runtime.team.stops.stop_of`): a follower at ``l <= r`` (Remark 4), a non-finite
state, a robot over the speed limit, a failed link or plant, or ``"interrupted"``.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from runtime.base.progress import Progress
from runtime.scenario.spec import Scenario
from runtime.sim.plan import RunPlan
from runtime.sim.recording import Recording
from runtime.sim.registry import backend
from runtime.team.log import SimulationLog
from runtime.team.stops import INTERRUPTED, Stop, stop_of


@dataclass
class Run:
    """One simulated run: its log, how it ended, its cost."""

    scenario: str
    controller: str
    log: SimulationLog
    stop: Stop | None
    seconds: float
    settings: Scenario | None = None  # the scenario as run (its model included)
    #: What the robots ran on: "model" (eq. 1 or 3), "mujoco", or a plant's ``name``.
    plant: str = "model"
    #: The team's MJCF of a run on MuJoCo (:mod:`runtime.sim.plants.mjcf`), else None.
    mjcf: str | None = None
    #: Where a run with a plant outside CasADi spent its time (:class:`Recording` ``cost``).
    cost: dict | None = None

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


@contextmanager
def sigint_flag() -> Iterator[Callable[[], bool]]:
    """Ctrl-C as a flag to poll (module docstring)."""
    hit: list[bool] = []
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: hit.append(True))
    try:
        yield lambda: bool(hit)
    finally:
        signal.signal(signal.SIGINT, previous)


def execute(plan: RunPlan, progress: bool = True) -> Run:
    """Run ``plan`` on its backend and return the logged :class:`Run`."""
    sc, lay = plan.scenario, plan.layout
    bar = Progress(plan.n_periods, f"{sc.name} {plan.variant}") if progress else None
    rec = Recording(plan.n_logged_max, (lay.n_robots, lay.n_followers), plan.log_every, bar)
    start = time.perf_counter()
    with sigint_flag() as poll:
        rec.poll = poll
        ending = backend(plan.backend).run(plan, rec)
    if bar:
        bar.close()
    seconds = time.perf_counter() - start
    problem = ending.problem
    stop = ending.stop or (stop_of(problem, sc) if problem is not None else None)
    every = plan.log_every
    logged = -(-ending.done // every)
    log = SimulationLog.from_rows(
        {n: a[:, :logged] for n, a in rec.store.items()},
        period=plan.period * every,
        robot_ids=sc.robot_ids,
        follower_ids=sc.follower_ids,
        leader_index=lay.leader_index,
        desired=sc.desired(),
        controller=plan.variant,
        scenario=sc.name,
        radius=sc.radius,
        delta=plan.delta,
        lost=sc.streams().lost_count(ending.done)[::every],
    )
    mjcf = getattr(plan.plant, "xml", None)
    return Run(sc.name, plan.variant, log, stop, seconds, sc, plan.plant_name, mjcf, rec.cost)


__all__ = ["Run", "execute", "sigint_flag"]

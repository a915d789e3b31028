"""The closed loop over a plant other than eq. (3), one controller period at a time.

Per period ``n`` (``t = n T``): the team step of :mod:`runtime.step` (or
:mod:`runtime.team`) built with ``integrate=False`` takes the plant's measured state as
its ``X`` and applies ``[sensing]`` and ``[communication]`` to it as for every plant
(the noise and arrivals of period ``n``), runs every follower's controller and the
leader's tracker, bounds the inputs (``[actuators]``) and logs the period; the plant
then holds the bounded inputs ``U`` for the period (:meth:`Plant.step`) and returns the
next measured state. The stop checks of :func:`runtime.team.chunk_problem` run on every
period's log, the plant's own (:meth:`Plant.stop_reason`) after its step; either keeps
the log of the periods before (the plant's stop: up to and including the period whose
physics failed).

In the log, ``d`` is eq. (8)'s ``d`` of the model at the measured state with the run's
Delta and pi, not the physics' own uncertainty (which no model gives).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, cast

import casadi as ca
import numpy as np

from runtime.imperfections import Streams
from runtime.log import row_counts
from runtime.outcome import INTERRUPTED, Problem
from runtime.progress import Progress
from runtime.scenario import Scenario
from runtime.sim.plants import Plant
from runtime.step import CONSTANTS, STATE, chunk_function, pack, split_logs, team_layout
from runtime.team import chunk_problem


@dataclass
class LoopCost:
    """Where a closed loop's wall time went [s]: the plant's steps, the controller's step
    (CasADi), the rest (logging, stop checks, Python)."""

    plant: float = 0.0
    controller: float = 0.0
    total: float = 0.0

    @property
    def overhead(self) -> float:
        return self.total - self.plant - self.controller

    def to_json(self) -> dict[str, float]:
        return {
            "plant_s": self.plant,
            "controller_s": self.controller,
            "overhead_s": self.overhead,
            "total_s": self.total,
        }


def _period_inputs(streams: Streams, n: int) -> np.ndarray:
    """Period ``n``'s noise ``e`` (column-major) and arrivals: ``W`` of one period."""
    e = streams.noise(n, 1).reshape(-1)
    return np.concatenate([e, streams.arrivals(n, 1).reshape(-1).astype(float)])


def run_closed_loop(
    step: ca.Function,
    scenario: Scenario,
    plant: Plant,
    n_periods: int,
    state: Mapping[str, np.ndarray],
    consts: Mapping[str, np.ndarray | float],
    store: dict[str, np.ndarray],
    bar: Progress | None,
    every: int,
    interrupted: Callable[[], bool] | None = None,
) -> tuple[int, Problem | None, str | None, LoopCost]:
    """Run ``n_periods`` of ``step`` (built with ``integrate=False``) against ``plant``
    from ``state`` (its ``X``: the plant's state at ``t = 0``, which :meth:`Plant.reset`
    receives). Returns (periods logged, a controller-side problem, the plant's stop
    reason, the cost split). ``interrupted`` is a callable polled every period (Ctrl-C)."""
    T = scenario.controller_period
    lay = team_layout(scenario)
    N = lay.n_robots
    one = chunk_function(step, 1, T)
    try:
        one = one.expand()  # straight-line SX: a fifth of the MX call's time
    except RuntimeError:
        pass
    streams = scenario.streams()
    S, C = pack(state, STATE), pack(consts, CONSTANTS)
    n_x = 6 * N
    counts = row_counts(N, lay.n_followers)
    first_u = sum(counts[n] for n in list(counts)[: list(counts).index("u_plant")])
    u_rows = slice(first_u, first_u + 2 * N)
    plant.reset(np.asarray(state["X"], dtype=float))
    cost = LoopCost()
    start = time.perf_counter()
    done = 0
    problem: Problem | None = None
    physics: str | None = None
    buf = np.empty((sum(counts.values()), CHECK_EVERY), order="F")
    held = 0  # periods in buf, from period done - held
    # CasADi's buffer interface: the step reads and writes these arrays in place
    n0, W = np.zeros(1), np.zeros(one.nnz_in(3))
    S_next, col = np.zeros(S.size), np.zeros(buf.shape[0])
    buffer, evaluate = one.buffer()
    mem = cast(Any, buffer)  # the stubs know only the C++ overload with a size
    for i, arr in enumerate((n0, S, C, W)):
        mem.set_arg(i, memoryview(cast(Any, arr)))
    mem.set_res(0, memoryview(cast(Any, S_next)))
    mem.set_res(1, memoryview(cast(Any, col)))
    while done < n_periods and physics is None and problem is None:
        t0 = time.perf_counter()
        n0[0] = done
        W[:] = _period_inputs(streams, done)
        evaluate()
        t1 = time.perf_counter()
        cost.controller += t1 - t0
        buf[:, held] = col
        held += 1
        X = plant.step(np.reshape(col[u_rows], (2, N), order="F"))
        cost.plant += time.perf_counter() - t1
        S[:] = S_next
        S[:n_x] = X.ravel(order="F")
        done += 1
        physics = plant.stop_reason()
        if held == CHECK_EVERY or done == n_periods or physics is not None:
            problem = _flush(buf[:, :held], done - held, scenario, store, every)
            if problem is not None:
                done, physics = problem.period, None  # the log stops before the bad period
            held = 0
            if bar:
                bar.update(done)
            if problem is None and interrupted is not None and interrupted():
                problem = Problem(done, INTERRUPTED, None)
    cost.total = time.perf_counter() - start
    return done, problem, physics, cost


#: Periods between the controller-side stop checks (:func:`runtime.team.chunk_problem`);
#: a stop found truncates the log at its period, as the chunks of :mod:`runtime.simulate`.
CHECK_EVERY = 100


def _flush(
    L: np.ndarray, first: int, scenario: Scenario, store: dict[str, np.ndarray], every: int
) -> Problem | None:
    """Check and keep periods ``first ..`` (the columns of ``L``); the first bad period's
    problem (its log and those after it dropped), else None."""
    rows = split_logs(L, scenario)
    bad = chunk_problem(rows, scenario)
    count = L.shape[1] if bad is None else bad.period
    periods = np.arange(first, first + count)
    sel = periods[periods % every == 0]
    for name, arr in store.items():
        arr[:, sel // every] = rows[name][:, sel - first]
    return None if bad is None else dataclasses.replace(bad, period=first + bad.period)

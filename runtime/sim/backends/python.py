"""The Python backend: the plan's team step in CasADi's virtual machine.

The loop advances in chunks of ``K`` controller periods
(:func:`runtime.team.layout.chunk_function`: the periods unrolled into one Function, entered
once per chunk); after each chunk the log rows are checked
(:func:`runtime.team.step.chunk_problem`), and a bad period stops the run with the log of the
periods before. With a plant outside CasADi (:class:`runtime.sim.plants.Plant`) the loop
goes one period at a time: the step without the plant
(:class:`runtime.sim.controller.TeamController`) gives the inputs, the plant the next
measured state.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from runtime.scenario.imperfections import Streams
from runtime.sim.backends import Entry
from runtime.sim.controller import TeamController
from runtime.sim.plan import RunPlan
from runtime.sim.recording import Ending, Recording
from runtime.team.layout import (
    CONSTANTS,
    STATE,
    chunk_function,
    initial_step_state,
    pack,
    run_constants,
    split_logs,
    unpack,
)
from runtime.team.step import chunk_problem
from runtime.team.stops import NONFINITE, Problem, Stop


def chunk_inputs(streams: Streams, start: int, count: int) -> np.ndarray:
    """Column ``k``: period ``start + k``'s noise ``e`` (6 x N, column-major) and arrivals
    (F): the ``W`` of :func:`runtime.team.layout.chunk_function`."""
    e = streams.noise(start, count)  # (count, N, 6): row k is e of period k, column-major
    arrive = streams.arrivals(start, count)
    return np.hstack([e.reshape(count, -1), arrive.astype(float)]).T


def _chunks(plan: RunPlan, rec: Recording) -> Ending:
    sc, step = plan.scenario, plan.step()
    n_periods, T = plan.n_periods, plan.period
    K = max(1, min(plan.chunk, n_periods))
    chunks = {K: chunk_function(step, K, T)}
    streams = sc.streams()
    state = initial_step_state(sc, plan.X0)
    S, C = pack(state, STATE), pack(run_constants(sc, plan.delta), CONSTANTS)
    done = 0
    while done < n_periods:
        k = min(K, n_periods - done)
        if k not in chunks:
            chunks[k] = chunk_function(step, k, T)
        S_next, L = chunks[k](done, S, C, chunk_inputs(streams, done, k))
        rows = split_logs(np.array(L), sc)
        bad = chunk_problem(rows, sc)
        if bad is not None:  # the log keeps the periods before the bad one
            rec.keep(rows, done, bad.period)
            return Ending(done + bad.period, dataclasses.replace(bad, period=done + bad.period))
        rec.keep(rows, done, k)
        S = np.array(S_next).ravel()
        done += k
        if not np.all(np.isfinite(unpack(S, step, ("X",))["X"])):
            return Ending(done, Problem(done, NONFINITE, None))
        rec.update(done)
        stopped = rec.interrupted(done)
        if stopped is not None:  # Ctrl-C: the periods logged so far are the run
            return stopped
    return Ending(done)


def team_state(measured: np.ndarray, before: np.ndarray, T: float) -> np.ndarray:
    """The ``6 x N`` team state of what a plant returned: its ``6 x N`` state as it is, or
    (a kinematic plant of eq. 1) its ``3 x N`` poses with the period's mean rates
    ``(q_next - q) / T`` (the heading's change wrapped to ``(-pi, pi]``) as rows 3-5."""
    if measured.shape[0] == 6:
        return measured
    change = measured - before[0:3]
    change[2] = np.angle(np.exp(1j * change[2]))
    return np.vstack([measured, change / T])


#: Periods a plant run holds before its stop checks (:func:`runtime.team.step.chunk_problem`) and
#: its log copy; a bad period among them truncates the log at it, as a chunk's does.
CHECK_EVERY = 100


def _external(plan: RunPlan, rec: Recording) -> Ending:
    """The controllers here, the plan's plant stepping the team (module docstring); the
    wall time's split goes to ``rec.cost``."""
    assert plan.plant is not None
    sc, plant = plan.scenario, plan.plant
    ctrl = TeamController(plan)
    X = plan.X0
    clock = time.perf_counter
    start = clock()
    spent = {"plant": 0.0, "controller": 0.0}
    held = np.empty((ctrl.column.size, CHECK_EVERY), order="F")
    count = 0  # periods in ``held``, the last of them period n
    try:
        plant.reset(X if plan.models.order == 2 else X[0:3])
        ctrl.reset(X)
        for n in range(plan.n_periods):
            t0 = clock()
            U = ctrl.advance(X)
            t1 = clock()
            held[:, count] = ctrl.column
            count += 1
            measured = np.asarray(plant.step(U), dtype=float)
            t2 = clock()
            spent["controller"] += t1 - t0
            spent["plant"] += t2 - t1
            X = team_state(measured, X, plan.period)
            why = plant.stop_reason()
            finite = bool(np.all(np.isfinite(X)))
            if count < CHECK_EVERY and n + 1 < plan.n_periods and why is None and finite:
                continue
            first, rows = n + 1 - count, split_logs(held[:, :count], sc)
            bad = chunk_problem(rows, sc)
            if bad is not None:  # the log keeps the periods before the bad one
                rec.keep(rows, first, bad.period)
                return Ending(
                    first + bad.period, dataclasses.replace(bad, period=first + bad.period)
                )
            rec.keep(rows, first, count)
            count = 0
            if why is not None:
                return Ending(n + 1, stop=Stop(why, (n + 1) * plan.period, None))
            if not finite:
                return Ending(n + 1, Problem(n + 1, NONFINITE, None))
            rec.update(n + 1)
            stopped = rec.interrupted(n + 1)
            if stopped is not None:
                return stopped
        return Ending(plan.n_periods)
    finally:
        total = clock() - start
        rec.cost = {
            "plant_s": spent["plant"],
            "controller_s": spent["controller"],
            "overhead_s": total - spent["plant"] - spent["controller"],
            "total_s": total,
        }


def run(plan: RunPlan, recording: Recording) -> Ending:
    """The plan's run in CasADi's VM, or with its plant outside CasADi (module docstring)."""
    return _external(plan, recording) if plan.plant is not None else _chunks(plan, recording)


BACKEND = Entry("python", run)

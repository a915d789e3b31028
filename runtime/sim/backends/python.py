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
from typing import Any, cast

import casadi as ca
import numpy as np

from runtime.scenario.imperfections import Streams
from runtime.sim.backends import Entry
from runtime.sim.channels import TrueD, complete_rows, split_rows
from runtime.sim.controller import TeamController
from runtime.sim.plan import RunPlan
from runtime.sim.recording import Ending, Recording
from runtime.team.layout import (
    CONSTANTS,
    PER_PERIOD,
    STATE,
    chunk_function,
    initial_step_state,
    pack,
    run_constants,
    split_logs,
)
from runtime.team.step import chunk_problem
from runtime.team.stops import NONFINITE, Problem, Stop


def chunk_inputs(streams: Streams, start: int, count: int) -> np.ndarray:
    """Column ``k``: period ``start + k``'s noise ``e`` (6 x N, column-major) and arrivals
    (F): the ``W`` of :func:`runtime.team.layout.chunk_function`."""
    e = streams.noise(start, count)  # (count, N, 6): row k is e of period k, column-major
    arrive = streams.arrivals(start, count)
    return np.hstack([e.reshape(count, -1), arrive.astype(float)]).T


class _Chunk:
    """``chunk_function(step, K, T, norms=True)`` evaluated through CasADi's buffer
    interface on arrays it reads and writes in place (no conversion of its outputs)."""

    def __init__(self, step: ca.Function, K: int, T: float, n_s: int, n_c: int, n_w: int):
        fn = chunk_function(step, K, T, norms=True)
        self.n0, self.S, self.C = np.zeros(1), np.zeros(n_s), np.zeros(n_c)
        self.W = np.zeros((n_w, K), order="F")
        self.S_next = np.zeros(n_s)
        self.L = np.zeros((fn.size1_out(1), K), order="F")
        buffer, trigger = fn.buffer()
        # the evaluator itself, not the partial around it: a profile then names the VM's time
        # (casadi's _function_buffer_eval, beside Function_call)
        self._eval, self._eval_args = trigger.func, trigger.args
        mem = cast(Any, buffer)  # the stubs know only the C++ overload with a size
        for i, arr in enumerate((self.n0, self.S, self.C, self.W)):
            mem.set_arg(i, memoryview(cast(Any, arr.reshape(-1, order="F"))))
        mem.set_res(0, memoryview(cast(Any, self.S_next)))
        mem.set_res(1, memoryview(cast(Any, self.L.reshape(-1, order="F"))))
        self._buffer = buffer  # keeps the arrays' views alive with the evaluator

    def evaluate(self) -> None:
        """One evaluation: reads the input arrays, writes ``S_next`` and ``L``."""
        self._eval(*self._eval_args)


def _chunks(plan: RunPlan, rec: Recording) -> Ending:
    sc, lay, channels = plan.scenario, plan.layout, plan.channels
    step = plan.step(channels=channels)
    n_periods, T = plan.n_periods, plan.period
    K = max(1, min(plan.chunk, n_periods))
    streams = sc.streams()
    state = initial_step_state(sc, plan.X0)
    S, C = pack(state, STATE), pack(run_constants(sc, plan.delta), CONSTANTS)
    n_w = sum(step.numel_in(n) for n in PER_PERIOD)
    chunks: dict[int, _Chunk] = {}
    x_rows, u_rows = _state_slice(step, "X"), _state_slice(step, "U_prev")
    true_d = TrueD(plan.true_d(), plan.robot_parameters, sc.radius, T)
    done = 0
    while done < n_periods:
        k = min(K, n_periods - done)
        if k not in chunks:
            chunks[k] = _Chunk(step, k, T, S.size, C.size, n_w)
        ch = chunks[k]
        ch.n0[0] = done
        ch.S[:] = S
        ch.C[:] = C
        ch.W[:] = chunk_inputs(streams, done, k)
        ch.evaluate()
        rows = complete_rows(split_rows(ch.L, lay, channels), lay, S[u_rows], true_d, done)
        bad = chunk_problem(rows, sc)
        if bad is not None:  # the log keeps the periods before the bad one
            rec.keep(rows, done, bad.period)
            return Ending(done + bad.period, dataclasses.replace(bad, period=done + bad.period))
        rec.keep(rows, done, k)
        S = ch.S_next.copy()
        done += k
        if not np.all(np.isfinite(S[x_rows])):
            return Ending(done, Problem(done, NONFINITE, None))
        rec.update(done)
        stopped = rec.interrupted(done)
        if stopped is not None:  # Ctrl-C: the periods logged so far are the run
            return stopped
    return Ending(done)


def _state_slice(step: ca.Function, name: str) -> slice:
    """Where the state part ``name`` sits in the packed state (:func:`runtime.team.layout.pack`)."""
    i = 0
    for n in STATE:
        if n == name:
            return slice(i, i + step.numel_in(n))
        i += step.numel_in(n)
    raise KeyError(name)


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

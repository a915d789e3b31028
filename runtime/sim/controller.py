"""The team's controllers without the plant: one controller period from a measured state.

:class:`TeamController` evaluates the plan's team step built without eq. 3's plant
(:meth:`runtime.sim.plan.RunPlan.step` with ``integrate=False``): from the team's state as
a plant outside CasADi measured it, every robot's sensing, the links, every follower's
controller (eq. 13-21), the leader's tracker and the input bounds of ``[actuators]``; it
returns the inputs the plant is to hold for the period and the period's log column. The
controllers' own state (Theta, the held messages, the delay line, the previous inputs,
the leader's reference) stays here between periods, packed as
:func:`runtime.team.layout.chunk_function`'s ``S``.

The step is one period of :func:`runtime.team.layout.chunk_function` expanded to straight-line
SX where CasADi can (a fifth of the MX call's time) and called through CasADi's buffer
interface on arrays it reads and writes in place; the noise and arrivals are drawn
:data:`BLOCK` periods at a time (the same draws as period by period).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from runtime.sim.plan import RunPlan
from runtime.team.layout import (
    CONSTANTS,
    STATE,
    chunk_function,
    initial_step_state,
    pack,
    run_constants,
    split_logs,
)
from runtime.team.log import row_counts

#: Periods of noise and arrivals drawn at once.
BLOCK = 100


class TeamController:
    """Controller periods of a plan's team, one at a time (module docstring)."""

    def __init__(self, plan: RunPlan) -> None:
        self.plan = plan
        self.step = plan.step(integrate=False)
        one = chunk_function(self.step, 1, plan.period)
        try:
            one = one.expand()
        except RuntimeError:  # a Function without an SX expansion stays MX
            pass
        self.streams = plan.scenario.streams()
        lay = plan.layout
        N = lay.n_robots
        counts = row_counts(N, lay.n_followers)
        names = list(counts)
        first = sum(counts[n] for n in names[: names.index("u_plant")])
        self._u_rows = slice(first, first + 2 * N)
        self._n_x = 6 * N
        self._n0 = np.zeros(1)
        self._S = np.zeros(one.nnz_in(1))
        self._C = pack(run_constants(plan.scenario, plan.delta), CONSTANTS)
        self._W = np.zeros(one.nnz_in(3))
        self._S_next = np.zeros(self._S.size)
        self.column = np.zeros(one.nnz_out(1))  # the last period's log column
        buffer, self._evaluate = one.buffer()
        mem = cast(Any, buffer)  # the stubs know only the C++ overload with a size
        for i, arr in enumerate((self._n0, self._S, self._C, self._W)):
            mem.set_arg(i, memoryview(cast(Any, arr)))
        mem.set_res(0, memoryview(cast(Any, self._S_next)))
        mem.set_res(1, memoryview(cast(Any, self.column)))
        self._buffer = buffer  # keeps the arrays' views alive with the evaluator
        self.reset(plan.X0)

    def reset(self, X0: np.ndarray) -> None:
        """The controllers' state at ``t = 0`` with the team at ``X0``."""
        state = initial_step_state(self.plan.scenario, np.asarray(X0, dtype=float))
        self._S[:] = pack(state, STATE)
        self._inputs = np.zeros((self._W.size, 0))
        self._first = 0
        self.n = 0

    def _period_inputs(self, n: int) -> np.ndarray:
        """Period ``n``'s noise ``e`` (column-major) and arrivals."""
        k = n - self._first
        if not 0 <= k < self._inputs.shape[1]:
            e = self.streams.noise(n, BLOCK)  # (BLOCK, N, 6): row k is period n + k's e
            arrive = self.streams.arrivals(n, BLOCK).astype(float)
            self._inputs = np.hstack([e.reshape(BLOCK, -1), arrive.reshape(BLOCK, -1)]).T
            self._first, k = n, 0
        return self._inputs[:, k]

    def advance(self, X: np.ndarray) -> np.ndarray:
        """Period ``n``'s inputs ``U`` (2 x N, bounded: what the plant holds) from the
        measured state ``X`` (6 x N); the period's log column is then :attr:`column`
        (the rows of :func:`runtime.team.layout.split_logs`), overwritten by the next period."""
        n = self.n
        self._n0[0] = n
        self._W[:] = self._period_inputs(n)
        self._S[: self._n_x] = np.asarray(X, dtype=float).ravel(order="F")
        self._evaluate()
        self._S[:] = self._S_next
        self.n = n + 1
        return np.reshape(self.column[self._u_rows], (2, -1), order="F").copy()

    def period(self, X: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """:meth:`advance`, with the period's log rows by name (one column each)."""
        U = self.advance(X)
        return U, split_logs(self.column.reshape(-1, 1).copy(), self.plan.scenario)


__all__ = ["BLOCK", "TeamController"]

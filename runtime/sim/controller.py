"""The team's controllers without the plant: one controller period from a measured state.

:class:`TeamController` evaluates the plan's team step built without eq. 3's plant
(:meth:`runtime.sim.plan.RunPlan.step` with ``integrate=False``): from the team's state as
a plant outside CasADi measured it, every robot's sensing, the links, every follower's
controller (eq. 13-21), the leader's tracker and the input bounds of ``[actuators]``; it
returns the inputs the plant is to hold for the period and the period's log rows. The
controllers' own state (Theta, the held messages, the delay line, the previous inputs,
the leader's reference) stays here between periods.
"""

from __future__ import annotations

import numpy as np

from runtime.log import LOG_NAMES
from runtime.sim.plan import RunPlan
from runtime.step import STATE, initial_step_state, run_constants


class TeamController:
    """Controller periods of a plan's team, one at a time (module docstring)."""

    def __init__(self, plan: RunPlan) -> None:
        self.plan = plan
        self.step = plan.step(integrate=False)
        self.streams = plan.scenario.streams()
        self.constants = run_constants(plan.scenario, plan.delta)
        self.reset(plan.X0)

    def reset(self, X0: np.ndarray) -> None:
        """The controllers' state at ``t = 0`` with the team at ``X0``."""
        self.state = initial_step_state(self.plan.scenario, np.asarray(X0, dtype=float))
        self.n = 0

    def period(self, X: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Period ``n``'s inputs ``U`` (2 x N, bounded: what the plant holds) from the
        measured state ``X`` (6 x N), and the period's log rows (one column each)."""
        n = self.n
        e = self.streams.noise(n, 1)[0].T  # (6, N)
        arrive = self.streams.arrivals(n, 1)[0].astype(float)
        args = {"t": n * self.plan.period, **self.state, **self.constants, "e": e}
        args["X"] = np.asarray(X, dtype=float)
        res = self.step.call(args | {"arrive": arrive})
        for name in STATE:
            self.state[name] = np.array(res[f"{name}_next"])
        self.state["X"] = np.asarray(X, dtype=float)
        self.n = n + 1
        rows = {name: np.array(res[name]).reshape(-1, 1) for name in LOG_NAMES}
        return np.array(self.state["U_prev"]), rows


__all__ = ["TeamController"]

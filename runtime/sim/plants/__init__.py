"""Plants outside CasADi: the protocol a physics engine or a robot simulator implements.

A plant replaces eq. (3)'s RK4 (:mod:`runtime.team.plant`) in a run: the Python backend
(:mod:`runtime.sim.backends.python`) then calls the controllers' period step without the
plant (:class:`runtime.sim.controller.TeamController`) and hands its inputs to the plant,
one controller period ``T`` at a time. Modules ``runtime/sim/plants/<name>.py`` implement
:class:`Plant`: :mod:`.mujoco` (the team on MuJoCo: wheels, castors, contacts; its MJCF
from :mod:`.mjcf`, its options :mod:`.options`) and :mod:`.robotarium` (the Robotarium's
simulator).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Plant(Protocol):
    """The team's plant, stepped one controller period at a time.

    States are arrays with a column per robot (leader first, the followers in the
    scenario's order): for a team of order 2 ``(6, N)``, ``[x, y, theta, xdot, ydot,
    thetadot]``, and inputs ``(2, N)``, ``[alpha, beta]`` (eq. 3); for a team of order 1
    (a kinematic plant, eq. 1) ``(3, N)`` poses and inputs ``[v, w]``. The inputs are the
    controllers' after the scenario's ``[actuators]`` bounds.
    """

    def reset(self, X0: np.ndarray) -> None:
        """Put the team at ``X0`` at ``t = 0``."""

    def step(self, U: np.ndarray) -> np.ndarray:
        """Hold ``U`` for one controller period; return the measured team state."""

    def stop_reason(self) -> str | None:
        """Why the plant cannot go on (e.g. a collision in the engine), else None."""

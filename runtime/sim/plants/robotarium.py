"""The Robotarium's own simulator (``rps``) as a plant.

:class:`RobotariumPlant` wraps ``rps.robotarium.Robotarium``: its explicit Euler step of
the unicycle (eq. 1) every 0.033 s, its clipping of ``v`` and ``w`` in
``set_velocities``, and its checks (boundary, collision, actuator: ``_validate``, run in
each ``step`` before the poses move) as stop reasons. The team's state is the ``3 x N``
poses. ``rps`` keeps its error counts in a mutable default argument (``_validate(self,
errors={})``), so a second ``Robotarium`` in one process inherits the first one's errors:
:func:`runtime.export.robotarium_run.run_in_own_process` runs each closed loop in a process
of its own.

The closed loop on it is :mod:`runtime.export.robotarium_run`'s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from runtime.base.errors import FormationError

#: The install command named when ``rps`` is missing.
INSTALL = (
    "pip install 'formation-smc[robotarium]' (robotarium_python_simulator==0.0.0, cvxopt==1.3.3)"
)
#: The simulator's error keys, in the order they are reported.
ERRORS = ("boundary", "collision", "actuator")


def rps_robotarium() -> Any:
    """``rps.robotarium``, or the refusal naming the install command."""
    try:
        import rps.robotarium as robotarium
    except ImportError:
        raise FormationError(f"the Robotarium plant needs rps: {INSTALL}") from None
    return robotarium


class RobotariumPlant:
    """The Robotarium's simulator behind the plant protocol (module docstring)."""

    #: The plant's name in a run's results (``Run.plant``, ``metrics.json``).
    name = "robotarium"

    def __init__(self) -> None:
        self._robotarium = rps_robotarium()
        self._sim: Any = None
        self._stop: str | None = None
        self._steps = 0

    def reset(self, X0: np.ndarray) -> None:
        """A new simulator with the robots at the poses ``X0`` (``3 x N``)."""
        X0 = np.array(X0, dtype=float)
        self._sim = self._robotarium.Robotarium(
            number_of_robots=int(X0.shape[1]),
            show_figure=False,
            sim_in_real_time=False,
            initial_conditions=X0.copy(),
        )
        self._stop, self._steps = None, 0
        self._poses = np.array(self._sim.get_poses(), dtype=float)

    def step(self, U: np.ndarray) -> np.ndarray:
        """Send ``U`` (``2 x N``), step the simulator once, return its poses (a copy)."""
        sim = self._sim
        sim.set_velocities(np.arange(U.shape[1]), np.array(U, dtype=float))
        sim.step()
        self._steps += 1
        errors = getattr(sim, "_errors", {})
        hit = [k for k in ERRORS if errors.get(k)]
        if hit and self._stop is None:
            self._stop = f"the Robotarium simulator reports a {hit[0]} error at step {self._steps}"
        self._poses = np.array(sim.get_poses(), dtype=float)
        return self._poses.copy()

    def stop_reason(self) -> str | None:
        return self._stop

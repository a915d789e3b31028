"""The plants of a run: each holds the team's state and steps it by one controller period.

A plant has ``reset(X0)`` (the team's state at ``t = 0``), ``step(U) -> X`` (``U`` held for
one controller period, the measured team state returned) and ``stop_reason() -> str |
None`` (why the run must stop, once it must)::

    class Plant(Protocol):
        def reset(self, X0: numpy.ndarray) -> None: ...
        def step(self, U: numpy.ndarray) -> numpy.ndarray: ...
        def stop_reason(self) -> str | None: ...

For eq. (3) and MuJoCo (:mod:`.mujoco`) ``X`` is ``6 x N`` (columns ``[x, y, theta, xdot,
ydot, thetadot]``, leader first, as :mod:`runtime.plant`) and ``U`` is ``2 x N``
(``[alpha, beta]``); the Robotarium's (:mod:`.robotarium`) state is its ``3 x N`` poses.
:mod:`.loop` closes the loop over a plant of the first kind with the controllers of
:mod:`runtime.step`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Plant(Protocol):
    """A team's plant, stepped one controller period at a time (module docstring)."""

    def reset(self, X0: np.ndarray) -> None: ...

    def step(self, U: np.ndarray) -> np.ndarray: ...

    def stop_reason(self) -> str | None: ...

"""Plants other than eq. (3): a team's robots in a physics engine (MuJoCo).

A plant holds the team's true state and advances it one controller period at a time::

    class Plant(Protocol):
        def reset(self, X0: numpy.ndarray) -> None: ...         # the team's state at t = 0
        def step(self, U: numpy.ndarray) -> numpy.ndarray: ...  # U held for one period;
                                                                # the measured team state
        def stop_reason(self) -> str | None: ...

``X`` is ``6 x N`` (columns ``[x, y, theta, xdot, ydot, thetadot]``, leader first, as
:mod:`runtime.plant`), ``U`` is ``2 x N`` (``[alpha, beta]``). :mod:`.loop` closes the
loop over such a plant with the controllers of :mod:`runtime.step`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Plant(Protocol):
    """A team's plant, stepped one controller period at a time (module docstring)."""

    def reset(self, X0: np.ndarray) -> None: ...

    def step(self, U: np.ndarray) -> np.ndarray: ...

    def stop_reason(self) -> str | None: ...

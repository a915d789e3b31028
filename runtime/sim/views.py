"""What every follower's controller sees, period after period, in NumPy.

The sensing and the links of a run outside the team step: the PIL backend's host loop
(its controllers on the target) and the export's closed-loop golden inputs
(:func:`runtime.export.golden.closed_loop_inputs`, from a logged run) use it, in the
order of the other backends (``runtime/team/step.py`` ``team_step_function``,
``templates/csim/driver.c.jinja``
``fsim_sense``): per period ``n``, every robot's measured state ``X + e`` (the noise of
:mod:`runtime.scenario.imperfections`) and its message ``[X + e, U_prev]``; every follower's
view of each reference robot's message (an l-l follower holds two, over its one link):
the current one over an ideal link, else the one of period ``n - delay`` when it
arrives, else the one it holds. At ``t = 0`` every follower holds its reference robots'
initial states with ``U_prev = 0``.
"""

from __future__ import annotations

import numpy as np

from runtime.scenario.imperfections import Streams
from runtime.team.layout import TeamLayout

#: Entries of a robot's message: ``[q (3), dq (3), U_prev (2)]``.
MESSAGE = 8
#: Periods of noise and arrivals drawn at once.
BLOCK = 64


class Views:
    """The followers' views of their reference robots' messages, period after period."""

    def __init__(self, layout: TeamLayout, streams: Streams, X0: np.ndarray) -> None:
        self.layout, self.streams = layout, streams
        N = layout.n_robots
        self.ring = layout.history + 1  # the messages of periods n - longest .. n
        self.hist = np.zeros((self.ring, MESSAGE, N))
        self.columns = {fv: k for k, fv in enumerate(layout.views)}
        robots = [j for _, j in layout.views]
        self.held = np.vstack([X0[:, robots], np.zeros((2, len(robots)))])
        self.delay = [
            k if linked else -1 for k, linked in zip(layout.delays, layout.linked, strict=True)
        ]
        self._block: tuple[int, np.ndarray | None, np.ndarray | None] = (-BLOCK, None, None)

    def _draws(self, n: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Period ``n``'s noise ``(N, 6)`` and arrivals ``(F,)`` (None: none)."""
        start, noise, arrive = self._block
        if not start <= n < start + BLOCK:
            start = n
            noise = self.streams.noise(n, BLOCK) if self.streams.noisy else None
            arrive = self.streams.arrivals(n, BLOCK) if self.streams.linked else None
            self._block = (start, noise, arrive)
        k = n - start
        return (
            None if noise is None else noise[k],
            None if arrive is None else arrive[k],
        )

    def sense(self, n: int, X: np.ndarray, U_prev: np.ndarray) -> np.ndarray:
        """Period ``n``: every robot's measured state (``6 x N``, returned) and message,
        and every follower's views (:meth:`view`)."""
        e, arrive = self._draws(n)
        seen = X if e is None else X + e.T
        msg = np.vstack([seen, U_prev])
        self.hist[n % self.ring] = msg
        for k, (f, robot) in enumerate(self.layout.views):
            delay = self.delay[f]
            if delay < 0:
                self.held[:, k] = msg[:, robot]
            elif arrive is not None and arrive[f]:
                self.held[:, k] = self.hist[(n - delay) % self.ring][:, robot]
        return seen

    def view(self, follower: int, robot: int) -> np.ndarray:
        """The message (:data:`MESSAGE` entries) ``follower`` holds from ``robot``."""
        return self.held[:, self.columns[(follower, robot)]]

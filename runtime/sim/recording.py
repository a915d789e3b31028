"""What a backend fills and returns: the log buffers, progress and Ctrl-C, the ending.

The runner (:func:`runtime.sim.run.execute`) gives every backend one :class:`Recording`:
the run's log arrays (every ``log_every``-th period), the progress bar and the Ctrl-C
flag, the one place a backend reports progress and learns it should stop. A backend
returns an :class:`Ending`: the periods it ran and why it stopped, if it did.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from runtime.base.progress import Progress
from runtime.team.log import row_buffers
from runtime.team.stops import INTERRUPTED, Problem, Stop


@dataclass(frozen=True)
class Ending:
    """How a backend's run ended: ``done`` periods run and logged; the ``problem`` that
    stopped it (:mod:`runtime.team.stops`), or the ``stop`` of a failed link or plant."""

    done: int
    problem: Problem | None = None
    stop: Stop | None = None


class Recording:
    """The log arrays of a run (``store``: ``rows x columns`` per log name, every
    ``every``-th period), its progress bar and its Ctrl-C flag."""

    def __init__(
        self, n_rows: int, sizes: tuple[int, int], every: int, bar: Progress | None
    ) -> None:
        self.store: dict[str, np.ndarray] = row_buffers(n_rows, *sizes)
        self.every = every
        self.bar = bar
        self.poll: Callable[[], bool] = lambda: False
        #: A backend's split of its wall time [s] (``plant_s``, ``controller_s``,
        #: ``overhead_s``, ``total_s``), where it measures one.
        self.cost: dict[str, float] | None = None

    def keep(self, rows: dict[str, np.ndarray], first: int, count: int) -> None:
        """Copy periods ``first .. first + count - 1`` of ``rows`` into the (decimated) log."""
        if self.every == 1:
            for n, arr in self.store.items():
                arr[:, first : first + count] = rows[n][:, :count]
            return
        periods = np.arange(first, first + count)
        sel = periods[periods % self.every == 0]
        for n, arr in self.store.items():
            arr[:, sel // self.every] = rows[n][:, sel - first]

    def update(self, done: int) -> None:
        """``done`` periods run so far."""
        if self.bar:
            self.bar.update(done)

    def interrupted(self, done: int) -> Ending | None:
        """The ending of a run Ctrl-C stopped after ``done`` periods, else None."""
        return Ending(done, Problem(done, INTERRUPTED, None)) if self.poll() else None

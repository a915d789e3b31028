"""The backends' protocol: every backend runs a plan and fills the same log.

A backend is registered by name (:mod:`runtime.sim.registry`): ``python`` (the team step
in CasADi's virtual machine, :mod:`.python`), ``c`` (the whole loop in C, :mod:`.c`),
``pil`` (the controllers on an emulated Cortex-M4, :mod:`.pil`). The runner
(:func:`runtime.sim.run.execute`) calls ``run`` with the plan and the recording it fills.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from runtime.sim.plan import RunPlan
from runtime.sim.recording import Ending, Recording


class Backend(Protocol):
    """One way of running a plan: fills ``recording.store``, reports progress through it,
    polls it for Ctrl-C between calls, and returns how the run ended."""

    name: str

    def run(self, plan: RunPlan, recording: Recording) -> Ending: ...


@dataclass(frozen=True)
class Entry:
    """A :class:`Backend` made of its name and its ``run`` function."""

    name: str
    run: Callable[[RunPlan, Recording], Ending]


__all__ = ["Backend", "Ending", "Entry", "Recording", "RunPlan"]

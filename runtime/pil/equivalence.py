"""How far the controllers on a target board are from the host and the Python backend.

One short closed-loop run of a scenario three ways: the PIL run on a board of
:mod:`runtime.pil.machines` (float or double controllers, arm-none-eabi-gcc and
newlib), the host twin of the same firmware (the same server and controller built
with the host's gcc against glibc, the same real type, the same host loop and plant)
and the double Python backend (eq. 3-21 in CasADi). PIL and host twin compute the
same operations on the same inputs, and ``+ - * /`` and ``sqrt`` are correctly
rounded on both: where they part, a libm routine rounded differently
(``docs/pil.md``, ``docs/targets.md``). :func:`compare` gives the largest difference
of ``l`` from each, and the first period at which each logged quantity of the PIL run
differs from the twin's, in the order they part.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from runtime.base.errors import FormationError
from runtime.model.functions import ModelFunctions
from runtime.pil.backend import Link, firmware_for, run
from runtime.scenario.spec import Scenario
from runtime.sim.plan import make_plan
from runtime.sim.recording import Recording
from runtime.sim.simulate import simulate

#: The logged quantities compared, in the order a difference travels through a step.
KEYS = ("d_hat", "u", "s", "psi", "l")


@dataclass(frozen=True)
class Equivalence:
    """One board and real type against its host twin and the Python backend."""

    board: str
    real: str
    variant: str
    periods: int
    max_dl_python: float
    max_dpsi_python: float
    max_dl_twin: float
    first_period: dict[str, int | None]

    @property
    def first(self) -> tuple[str, int] | None:
        """The quantity that parts first from the twin's, and its period (None: none)."""
        found = [(n, k) for k, n in self.first_period.items() if n is not None]
        if not found:
            return None
        n, k = min(found, key=lambda nk: (nk[0], KEYS.index(nk[1])))
        return k, n

    def to_json(self) -> dict:
        return asdict(self)


def pil_store(
    scenario: Scenario, funcs: ModelFunctions, variant: str, link: Link
) -> dict[str, np.ndarray]:
    """The log of a run with the controllers behind ``link``; FormationError if it stops."""
    plan = make_plan(scenario, variant, funcs=funcs, backend="pil")
    lay = plan.layout
    rec = Recording(plan.n_periods, (lay.n_robots, lay.n_followers), 1, None)
    ending = run(plan, rec, link=link)
    problem, stop = ending.problem, ending.stop
    if ending.done != plan.n_periods or problem is not None or stop is not None:
        raise FormationError(f"the run behind {link.target or 'QEMU'} stopped: {problem or stop}")
    return rec.store


def compare(
    scenario: Scenario, funcs: ModelFunctions, variant: str, board: str, real: str
) -> Equivalence:
    """The run of ``scenario`` with ``variant`` on ``board`` in ``real``, against its host
    twin and the Python backend."""
    firmware = firmware_for(scenario, funcs, board, real)
    pil = pil_store(scenario, funcs, variant, Link(firmware))
    twin = pil_store(scenario, funcs, variant, Link(firmware, "host"))
    log = simulate(scenario, variant, funcs, progress=False).log
    first: dict[str, int | None] = {}
    for key in KEYS:
        differs = np.any(pil[key] != twin[key], axis=0)
        first[key] = int(np.argmax(differs)) if np.any(differs) else None
    return Equivalence(
        board=board,
        real=real,
        variant=variant,
        periods=pil["l"].shape[1],
        max_dl_python=float(np.max(np.abs(pil["l"].T - log.l))),
        max_dpsi_python=float(np.max(np.abs(pil["psi"].T - log.psi))),
        max_dl_twin=float(np.max(np.abs(pil["l"] - twin["l"]))),
        first_period=first,
    )

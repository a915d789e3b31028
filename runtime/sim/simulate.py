"""The scenario runner: a team of robots under one controller variant, logged.

Robots start at rest at the scenario's poses; Theta starts at zero (eq. 13);
``Delta`` is drawn per eq. (30) from the scenario's seed (the same draws for
every controller of a comparison). :func:`simulate` is the run plan
(:func:`runtime.sim.plan.make_plan`: the scenario and the options, validated once) on
its backend (:mod:`runtime.sim.backends`) through the runner
(:func:`runtime.sim.run.execute`): a non-finite state or a follower reaching
``l <= r`` (where G is singular, Remark 4) stops the run with the reason, the time and
the follower, keeping the log of the periods before; so does a robot faster than the
scenario's ``speed_limit``, and Ctrl-C (reason ``"interrupted"``, on every backend).

The log is a :class:`runtime.team.log.SimulationLog`.
"""

from __future__ import annotations

from runtime.model.functions import ModelFunctions
from runtime.scenario.spec import Scenario
from runtime.sim.plan import (
    DEFAULT_CHUNK,
    initial_state,
    make_plan,
    plant_of,
    with_model,
    with_overrides,
)
from runtime.sim.plants import Plant
from runtime.sim.registry import names
from runtime.sim.resources import (
    MAX_SUBSTEPS,
    available_memory,
    check_resources,
    log_bytes,
    n_periods_of,
)
from runtime.sim.run import Run, execute
from runtime.team.stops import Stop

#: The registered backends (:mod:`runtime.sim.registry`).
BACKENDS = names()


def simulate(
    scenario: Scenario,
    variant: str,
    funcs: ModelFunctions | None = None,
    *,
    model: str | None = None,
    chunk: int = DEFAULT_CHUNK,
    progress: bool = True,
    backend: str = "python",
    log_every: int = 1,
    plant: Plant | str | None = None,
    target: str | None = None,
    real: str | None = None,
) -> Run:
    """Run ``scenario`` under controller ``variant`` and return the logged :class:`Run`.

    ``backend="python"`` evaluates the team step in CasADi's virtual machine;
    ``backend="c"`` runs the whole loop in C: the exported controller
    (``fsmc_step``) and the same plant Function (:mod:`runtime.sim.csim`), the
    same numbers bit for bit; ``backend="pil"`` runs every follower's ``fsmc_step``
    (float) on an emulated Cortex-M4 (:mod:`runtime.pil.backend`: QEMU's
    ``mps2-an386``) and the plant on the host. ``log_every = k`` keeps every k-th
    period in the log (large teams); the stop checks still see every period.
    ``model`` runs the scenario on another l-psi model (e.g. ``"kinematic"``);
    ``plant`` steps the team instead of eq. 3 (:class:`runtime.sim.plants.Plant`), or names
    the plant (default: the scenario's ``plant``): ``"model"`` (eq. 1 or 3) or ``"mujoco"``
    (the team on MuJoCo, :mod:`runtime.sim.plants.mujoco`; the Python backend).
    ``target`` and ``real`` choose the PIL backend's board (:mod:`runtime.pil.machines`,
    default ``mps2-an386``) and its controller's real type (default float).
    """
    plan = make_plan(
        with_model(scenario, model),
        variant,
        funcs=funcs,
        backend=backend,
        log_every=log_every,
        chunk=chunk,
        plant=plant,
        target=target,
        real=real,
    )
    return execute(plan, progress)


__all__ = [
    "BACKENDS",
    "MAX_SUBSTEPS",
    "Run",
    "Stop",
    "available_memory",
    "check_resources",
    "initial_state",
    "log_bytes",
    "n_periods_of",
    "plant_of",
    "simulate",
    "with_overrides",
]

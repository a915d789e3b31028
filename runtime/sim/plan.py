"""The run plan: a scenario plus the command line's options, validated once.

:func:`make_plan` turns a scenario, a controller variant and the options of a run into one
:class:`RunPlan`: the team (its layout, computed once), its models (loaded once,
:mod:`runtime.model.loader`), the controller's gains and variant (eq. 16-21), the
imperfections (``[sensing]``, ``[communication]``, ``[actuators]``), the adaptive law,
what is logged (every ``log_every``-th period), the stop checks, the duration and, for a
plant outside CasADi, that plant (:class:`runtime.sim.plants.Plant`: the caller's, or the
one the scenario's ``plant`` or ``--plant`` names, :func:`plant_named`). Every backend
(:mod:`runtime.sim.backends`) receives the plan; a combination no backend can run is
refused here, in one line that says why.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.control.sliding_mode import VARIANTS, ControllerConfig
from runtime.model.functions import ModelFunctions
from runtime.model.loader import load_model
from runtime.scenario.disturbances import DeltaSpec
from runtime.scenario.spec import Scenario
from runtime.sim.channels import vm_channels
from runtime.sim.plants import Plant
from runtime.sim.registry import names
from runtime.sim.resources import MAX_SUBSTEPS, check_resources, n_periods_of
from runtime.team.layout import TeamLayout, robot_parameters, team_layout
from runtime.team.log import LOG_NAMES
from runtime.team.step import (
    TeamModels,
    load_team_models,
    team_models,
    team_plant_function,
    team_step_function,
    true_d_function,
)

#: Controller periods the Python backend unrolls into one CasADi call.
DEFAULT_CHUNK = 100
#: Team plants built in this process (:func:`plant_of`), at most :data:`PLANTS_KEPT`.
_plants: dict[tuple, ca.Function] = {}
PLANTS_KEPT = 16
#: The log's d of the teams run in this process (:meth:`RunPlan.true_d`), as many.
_true_d: dict[tuple, ca.Function] = {}


def plant_of(
    scenario: Scenario, funcs: ModelFunctions, integrate: bool = True, with_d: bool = True
) -> ca.Function:
    """:func:`runtime.team.step.team_plant_function` of ``scenario``, built once per process for
    each model, team layout, timing and leader reference: the draws of a campaign and the
    controllers of a comparison share one plant (and the C backend's cache key of it).
    ``funcs`` is a key by identity (its CasADi Functions hash and compare as objects)."""
    lay = team_layout(scenario)
    key = (
        funcs,
        (lay.n_robots, lay.n_followers, lay.leader_index),
        scenario.controller_period,
        scenario.dt,
        scenario.controller_every,
        scenario.leader.reference,
        scenario.leader_controller,
        integrate,
        with_d,
    )
    if key not in _plants:
        if len(_plants) >= PLANTS_KEPT:
            _plants.pop(next(iter(_plants)))
        _plants[key] = team_plant_function(scenario, funcs, integrate, with_d)
    return _plants[key]


def initial_state(scenario: Scenario) -> np.ndarray:
    """``X0`` (6 x N): the scenario's poses, at rest."""
    poses = scenario.initial_poses()
    return np.vstack([poses.T, np.zeros((3, poses.shape[0]))])


@dataclass(frozen=True, eq=False)
class RunPlan:
    """One run, validated: what every backend needs and nothing it must look up again."""

    scenario: Scenario
    variant: str
    controller: ControllerConfig
    layout: TeamLayout
    models: TeamModels
    paper: ModelFunctions | None  # the team's model when every follower is l-psi of order 2
    backend: str
    n_periods: int
    log_every: int
    chunk: int
    delta: np.ndarray  # eq. 30, (N, 2)
    plant: Plant | None = None
    plant_name: str = "model"  # what the robots run on: "model" (eq. 1 or 3), "mujoco", ...
    target: str | None = None  # the PIL backend's board (None: its default)
    real: str | None = None  # the PIL controller's real type (None: float)
    _built: dict = field(default_factory=dict, repr=False)

    @property
    def period(self) -> float:
        """The controller period ``T``."""
        return self.scenario.controller_period

    @property
    def n_logged_max(self) -> int:
        """Log columns of a run that completes."""
        return -(-self.n_periods // self.log_every)

    @property
    def X0(self) -> np.ndarray:
        """The team's state at ``t = 0`` (:func:`initial_state`)."""
        return initial_state(self.scenario)

    @property
    def robot_parameters(self) -> np.ndarray:
        """``P``: every robot's Delta, pi and input bounds
        (:func:`runtime.team.layout.robot_parameters`)."""
        return robot_parameters(self.scenario, self.delta)

    def team_plant(self) -> ca.Function:
        """Everything of a period but the followers' controllers (the leader's tracker, the
        bounds, the true d of eq. 8, the plant of eq. 1 or 3:
        :func:`runtime.team.step.team_plant_function`), shared through :func:`plant_of` by the
        runs of a team of the paper's kind."""
        if "plant" not in self._built:
            if self.paper is not None:
                self._built["plant"] = plant_of(self.scenario, self.paper)
            else:
                self._built["plant"] = team_plant_function(self.scenario, self.models)
        return self._built["plant"]

    @property
    def channels(self) -> tuple[str, ...]:
        """The log channels the Python backend's step computes in the VM
        (:func:`runtime.sim.channels.vm_channels`: the others are derived from them)."""
        limited = bool(np.isfinite(self.robot_parameters[7:9]).any())
        return vm_channels(self.layout, limited)

    def true_d(self) -> ca.Function:
        """The log's ``d`` of one period (:func:`runtime.team.step.true_d_function`), built once
        per process for each model and team layout (every controller of a comparison, every
        draw of a campaign: it depends on neither)."""
        models = self.models if self.paper is None else self.paper
        key = (models, self.layout)
        if key not in _true_d:
            if len(_true_d) >= PLANTS_KEPT:
                _true_d.pop(next(iter(_true_d)))
            _true_d[key] = true_d_function(self.scenario, models)
        return _true_d[key]

    def step(self, integrate: bool = True, channels: tuple[str, ...] = LOG_NAMES) -> ca.Function:
        """The team's controller-period step (:func:`runtime.team.step.team_step_function`) with
        the log ``channels``, built once per plan; ``integrate=False`` leaves the plant of
        eq. 3 out (``X_next = X``: a plant outside CasADi steps the team)."""
        key = (integrate, channels)
        if key not in self._built:
            sc, cfg = self.scenario, self.controller
            models = self.models if self.paper is None else self.paper
            plant = None  # a team of the paper's kind shares its plant (plant_of)
            if self.paper is not None:
                plant = plant_of(sc, self.paper, integrate, "d" in channels)
            self._built[key] = team_step_function(sc, cfg, models, integrate, channels, plant)
        return self._built[key]


def _refuse(scenario: Scenario, why: str) -> FormationError:
    return FormationError(f"scenario {scenario.name!r}: {why}")


def _check(plan: RunPlan) -> None:
    """The combinations no backend runs, each refused in one line saying why."""
    sc = plan.scenario
    outside = _PLANT_BACKENDS.get(plan.plant_name, ("python",))
    if plan.plant is not None and plan.backend not in outside:
        raise _refuse(
            sc,
            f"a plant outside CasADi runs on --backend {' or '.join(outside)}, not "
            f"{plan.backend} (plant {plan.plant_name!r})",
        )


def make_plan(
    scenario: Scenario,
    variant: str,
    *,
    funcs: ModelFunctions | None = None,
    backend: str = "python",
    log_every: int = 1,
    chunk: int = DEFAULT_CHUNK,
    plant: Plant | str | None = None,
    target: str | None = None,
    real: str | None = None,
) -> RunPlan:
    """The validated plan of running ``scenario`` under ``variant`` on ``backend``.

    ``funcs`` runs an l-psi team on the caller's functions of an order-2 model instead
    of the scenario's ``model``; ``log_every = k`` keeps every k-th period in the log (the
    stop checks see every period); ``plant`` steps the team instead of eq. 3's RK4: a
    :class:`~runtime.sim.plants.Plant`, or a name of :data:`PLANT_NAMES` (``None``: the
    scenario's ``plant``);
    ``target`` and ``real`` choose the PIL backend's board (:mod:`runtime.pil.machines`,
    default ``mps2-an386``) and its controller's real type (default float)."""
    if int(log_every) != log_every or log_every < 1:
        raise FormationError(f"log_every must be a whole number >= 1, got {log_every}")
    if backend not in names():
        raise FormationError(f"unknown backend {backend!r} (choose from {', '.join(names())})")
    if variant not in VARIANTS:
        raise FormationError(f"unknown controller {variant!r} (choose from {', '.join(VARIANTS)})")
    if backend != "pil" and (target is not None or real is not None):
        raise FormationError("a target board and its real type are for --backend pil only")
    check_resources(scenario, int(log_every))
    if funcs is not None and not scenario.has_ll:
        models = None
        paper: ModelFunctions | None = funcs
    else:
        models = load_team_models(scenario)
        lpsi = load_model(scenario.model)
        paper = lpsi.model_functions if (models.ll is None and lpsi.paper_kind) else None
    if models is None:
        assert paper is not None
        models = team_models(paper)
    n_periods = n_periods_of(scenario)
    delta = scenario.draw_delta()
    if isinstance(plant, str) or plant is None:
        name = scenario.plant if plant is None else plant
        outside = plant_named(name, scenario, delta, backend, models.order)
    else:
        name, outside = str(getattr(plant, "name", type(plant).__name__)), plant
    plan = RunPlan(
        scenario=scenario,
        variant=variant,
        controller=scenario.controller.with_variant(variant),
        layout=team_layout(scenario),
        models=models,
        paper=paper,
        backend=backend,
        n_periods=n_periods,
        log_every=min(int(log_every), n_periods),  # keeps period 0 only either way
        chunk=max(1, int(chunk)),
        delta=delta,
        plant=outside,
        plant_name=name,
        target=target,
        real=real,
    )
    _check(plan)
    return plan


#: The plants a run names (``plant`` of a scenario, ``--plant``): eq. 1 or 3 in CasADi, or
#: the team on MuJoCo (:mod:`runtime.sim.plants.mujoco`).
PLANT_NAMES = ("model", "mujoco")
#: The backends that close the loop over a plant outside CasADi: the Python loop, and for
#: MuJoCo also the C backend's (:mod:`runtime.sim.plants.mujoco_c`).
_PLANT_BACKENDS = {"mujoco": ("python", "c")}


def plant_named(
    name: str, scenario: Scenario, delta: np.ndarray, backend: str, order: int
) -> Plant | None:
    """The plant ``name`` means for a run of ``scenario`` with ``delta`` (eq. 30): None for
    ``"model"`` (the backend's own eq. 1 or 3), the team on MuJoCo for ``"mujoco"``
    (second-order teams: it takes ``[alpha, beta]`` as wheel torques, §2)."""
    if name not in PLANT_NAMES:
        raise FormationError(f"unknown plant {name!r} (choose from {', '.join(PLANT_NAMES)})")
    if name == "model":
        return None
    if backend not in _PLANT_BACKENDS[name]:
        raise _refuse(
            scenario,
            f"plant {name!r} runs on --backend {' or '.join(_PLANT_BACKENDS[name])}, not {backend}",
        )
    if order != 2:
        raise _refuse(
            scenario,
            f"plant {name!r} drives the wheels with the torques of u = [alpha, beta] (eq. 3, "
            f"§2); model {scenario.model!r} is of order 1 (u = [v, w], velocities a wheel-speed "
            "servo would have to track, its gains not the controller setting the result): "
            "use a second-order model",
        )
    from runtime.sim.plants.mujoco import mujoco_team  # imports MuJoCo

    return mujoco_team(scenario, delta)


def with_overrides(
    scenario: Scenario,
    *,
    duration: float | None = None,
    dt: float | None = None,
    seed: int | None = None,
    prefix: str = "--",
) -> Scenario:
    """The scenario with the command line's ``--duration``, ``--dt``, ``--seed`` applied;
    an error names them with ``prefix`` (``""`` for the Python API's keyword arguments)."""
    changes: dict = {}
    if duration is not None:
        if not 0 < duration < math.inf:
            raise FormationError(f"{prefix}duration must be a finite number > 0, got {duration}")
        changes["duration"] = float(duration)
    if dt is not None:
        if not 0 < dt < math.inf:
            raise FormationError(f"{prefix}dt must be a finite number > 0, got {dt}")
        ratio = scenario.controller_period / dt
        if not ratio <= MAX_SUBSTEPS:  # also a ratio that overflows to inf
            raise FormationError(
                f"{prefix}dt {dt}: gives {ratio:.3g} plant steps per controller period of "
                f"{scenario.controller_period:g} s; at most {MAX_SUBSTEPS}"
            )
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise FormationError(
                f"{prefix}dt {dt}: the controller period {scenario.controller_period} s must "
                "be a whole multiple of the plant step"
            )
        changes["dt"] = float(dt)
    if seed is not None:
        if seed < 0:
            raise FormationError(f"{prefix}seed must be >= 0, got {seed}")
        d = scenario.delta
        changes["delta"] = DeltaSpec(d.low, d.high, int(seed))
    return dataclasses.replace(scenario, **changes) if changes else scenario


def with_model(scenario: Scenario, model: str | None) -> Scenario:
    """The scenario on another (l-psi) model, e.g. ``"kinematic"``; ``None`` keeps it."""
    if model is None:
        return scenario
    load_model(model)  # a clear error for an unknown model
    return dataclasses.replace(scenario, model=model)


__all__ = [
    "DEFAULT_CHUNK",
    "RunPlan",
    "initial_state",
    "make_plan",
    "plant_of",
    "with_model",
    "with_overrides",
]

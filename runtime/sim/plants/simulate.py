"""A scenario's run on MuJoCo: the team step without eq. (3), the team's MJCF, the loop.

:func:`run_on_mujoco` is what :func:`runtime.simulate.simulate` calls for
``plant = "mujoco"``: the step of :mod:`runtime.step` (the paper's teams) or of
:mod:`runtime.team` (l-l followers, first-order models) built with ``integrate=False``,
the team of :func:`runtime.sim.plants.mujoco.mujoco_team` and
:func:`runtime.sim.plants.loop.run_closed_loop` between them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from runtime.model_functions import ModelFunctions
from runtime.outcome import Problem, Stop
from runtime.progress import Progress
from runtime.scenario import Scenario
from runtime.sim.plants.loop import run_closed_loop
from runtime.sim.plants.mujoco import mujoco_team
from runtime.sliding_mode import ControllerConfig
from runtime.step import initial_step_state, team_step_function
from runtime.team import TeamModels, scheme_team_step_function


def run_on_mujoco(
    scenario: Scenario,
    cfg: ControllerConfig,
    funcs: ModelFunctions | None,
    team: TeamModels | None,
    n_periods: int,
    X0: np.ndarray,
    consts: Mapping[str, np.ndarray | float],
    delta: np.ndarray,
    store: dict[str, np.ndarray],
    bar: Progress | None,
    every: int,
    interrupted: Callable[[], bool],
) -> tuple[int, Problem | None, Stop | None, str, dict]:
    """Run the scenario's team on MuJoCo; returns (periods logged, a controller-side
    problem, the physics' stop, the MJCF, the cost split of
    :class:`runtime.sim.plants.loop.LoopCost`); ``interrupted`` is polled for Ctrl-C."""
    if funcs is not None:
        step = team_step_function(scenario, cfg, funcs, integrate=False)
    else:
        assert team is not None
        step = scheme_team_step_function(scenario, cfg, team, integrate=False)
    plant = mujoco_team(scenario, delta)
    done, problem, physics, cost = run_closed_loop(
        step, scenario, plant, n_periods, initial_step_state(scenario, X0), consts, store,
        bar, every, interrupted,
    )  # fmt: skip
    stop = Stop(physics, done * scenario.controller_period, None) if physics else None
    return done, problem, stop, plant.xml, cost.to_json()

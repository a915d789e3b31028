"""The plant FMU's variables and Function: the team of a scenario under eq. (3).

The Function is the runner's own plant of one controller period
(:func:`runtime.team.step.team_plant_function`, for every team): the leader's input from its
tracker, every robot's input bounded at its actuators, and RK4 of eq. (3) over T with the
inputs held and the disturbance pi(t) of eq. (31); the FMU's ``doStep`` calls its CasADi C
once per period.

Inputs: every follower's commanded input ``robot_<id>.u``. Outputs: every robot's state
``robot_<id>.x`` and the input its actuators applied over the last period
``robot_<id>.applied`` (what the robot's message carries to its followers: the
controller FMU's ``leader_input``), and ``status`` (0: stepped; 1: an input not finite;
2: the state would not be finite). Parameters (fixed): every robot's initial state, its
Delta (eq. 30, the scenario's draw), pi's amplitudes, frequency and phase (eq. 31) and
its input bounds (:data:`runtime.team.layout.ROBOT_ROWS`), and the radius. The leader's
reference starts at its initial pose. Measurement noise and lossy links are not in the
plant: they are the master's (between the plant's outputs and the controllers' inputs).
"""

from __future__ import annotations

import casadi as ca

from runtime.export.fmu.variables import Group, Layout
from runtime.scenario.spec import Scenario
from runtime.sim.simulate import initial_state, plant_of
from runtime.team.layout import ROBOT_ROWS, robot_parameters
from runtime.team.step import load_team_models, paper_functions, team_plant_function

#: ``status`` of the plant FMU.
PLANT_STATUS = {"ok": 0, "nonfinite_input": 1, "nonfinite_state": 2}

_ROW_DOCS = {
    "eps": "Delta's eps (eq. 30)",
    "eps_prime": "Delta's eps' (eq. 30)",
    "amp_x": "amplitude of pi in x (eq. 31)",
    "amp_y": "amplitude of pi in y (eq. 31)",
    "amp_theta": "amplitude of pi in theta (eq. 31)",
    "omega": "angular frequency of pi [rad/s] (eq. 31)",
    "phase": "phase of pi [rad] (eq. 31)",
    "alpha_max": "bound of |alpha| at the actuators (INF: none)",
    "beta_max": "bound of |beta| at the actuators (INF: none)",
}


def plant_function(scenario: Scenario) -> ca.Function:
    """``team_plant(t, X, ref, u_f, P, r) -> X_next, ref_next, u_leader, d, U, at_limit``
    of the scenario, as the runner builds it."""
    funcs = paper_functions(scenario)
    if funcs is not None:
        return plant_of(scenario, funcs)
    return team_plant_function(scenario, load_team_models(scenario))


def plant_layout(scenario: Scenario) -> Layout:
    """The plant FMU's variables; the parameters start with the scenario's values (its
    Delta draw: the runner's, :meth:`runtime.scenario.spec.Scenario.draw_delta`)."""
    ids = scenario.robot_ids
    X0 = initial_state(scenario)
    P = robot_parameters(scenario, scenario.draw_delta())
    groups = [Group("time", "time", (), "independent", "simulation time [s]")]
    for f in scenario.followers:
        groups.append(
            Group(
                f"u_{f.id}",
                f"robot_{f.id}.u",
                (2,),
                "input",
                f"robot {f.id}'s commanded input [alpha, beta]",
                [0.0, 0.0],
            )
        )
    for n in ids:
        groups.append(
            Group(
                f"x_{n}",
                f"robot_{n}.x",
                (6,),
                "output",
                f"robot {n}'s state [x, y, theta, xdot, ydot, thetadot]",
            )
        )
    for n in ids:
        groups.append(
            Group(
                f"applied_{n}",
                f"robot_{n}.applied",
                (2,),
                "output",
                f"the input robot {n}'s actuators applied over the last period",
            )
        )
    for j, n in enumerate(ids):
        groups.append(
            Group(
                f"x0_{n}",
                f"robot_{n}.x0",
                (6,),
                "fixed",
                f"robot {n}'s initial state",
                [float(x) for x in X0[:, j]],
            )
        )
    for j, n in enumerate(ids):
        for row, name in enumerate(ROBOT_ROWS):
            bound = name.endswith("_max")
            groups.append(
                Group(
                    f"p_{n}_{name}",
                    f"robot_{n}.{name}",
                    (),
                    "fixed",
                    _ROW_DOCS[name],
                    [float(P[row, j])],
                    low=0.0 if bound else -float("inf"),
                    finite=not bound,
                )
            )
    groups.append(
        Group(
            "radius",
            "radius",
            (),
            "fixed",
            "robot radius r [m]",
            [float(scenario.radius)],
            low=2.2250738585072014e-308,
        )
    )
    groups.append(
        Group(
            "status",
            "status",
            (),
            "output",
            "0: stepped; 1: an input not finite; 2: the state would not be finite",
            integer=True,
        )
    )
    return Layout(tuple(groups))

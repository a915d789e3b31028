"""The MuJoCo plant as the run plan's plant: the measurement against MuJoCo's own
kinematics, and the combinations the plan refuses (docs/run-plan.md, docs/physics.md)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("mujoco")

from runtime.base.errors import FormationError  # noqa: E402
from runtime.scenario.spec import load_scenario  # noqa: E402
from runtime.sim.plan import make_plan  # noqa: E402
from runtime.sim.plants.mujoco import MujocoPlant, mujoco_team  # noqa: E402
from runtime.sim.simulate import initial_state  # noqa: E402


def _measured_points(plant: MujocoPlant, qpos: np.ndarray) -> np.ndarray:
    """``(N, 3)`` the measured points ``p + R [d, 0, 0]`` at ``qpos`` by MuJoCo's own
    forward kinematics (``xpos``, ``xmat`` of ``mj_kinematics``)."""
    mj, m = plant.mj, plant.model
    data = mj.MjData(m)
    data.qpos[:] = qpos
    mj.mj_kinematics(m, data)
    arm = np.array([plant.offset, 0.0, 0.0])
    return np.array([data.xpos[b] + data.xmat[b].reshape(3, 3) @ arm for b in plant.bodies])


@pytest.mark.timeout(60)
def test_measured_state_is_mujocos_kinematics() -> None:
    """After 300 periods of torques the measured point ``(x, y) + d (cos, sin) theta`` is
    MuJoCo's ``p + R [d, 0, 0]`` and its velocity ``(xdot, ydot) + d thetadot (-sin, cos)``
    the central difference of that point along ``qvel`` (``mj_integratePos``, h = 1e-7 s):
    MuJoCo's kinematics, not the plant's formula on the quaternion."""
    scenario = load_scenario("line-circle")
    plant = mujoco_team(scenario, scenario.draw_delta())
    plant.reset(initial_state(scenario))
    U = np.array([[0.4, 0.2, -0.1], [1.5, -2.0, 0.5]])
    for _ in range(300):
        X = plant.step(U)
    mj, m, d = plant.mj, plant.model, plant.data
    h = 1e-7
    ahead, behind = d.qpos.copy(), d.qpos.copy()
    mj.mj_integratePos(m, ahead, d.qvel, h)
    mj.mj_integratePos(m, behind, d.qvel, -h)
    rate = (_measured_points(plant, ahead) - _measured_points(plant, behind)) / (2 * h)
    point = _measured_points(plant, d.qpos)
    th, off = X[2], plant.offset
    assert off > 0
    seen = X[0:2] + off * np.vstack([np.cos(th), np.sin(th)])
    np.testing.assert_allclose(seen, point[:, :2].T, atol=1e-9)
    moving = X[3:5] + off * X[5] * np.vstack([-np.sin(th), np.cos(th)])
    np.testing.assert_allclose(moving, rate[:, :2].T, atol=1e-7)
    assert np.ptp(X[2]) > 0.1 and np.abs(X[3:5]).max() > 0.05  # turned apart, moving


def test_a_name_in_the_plan_is_a_mujoco_plant_and_its_refusals_are_one_line() -> None:
    scenario = load_scenario("line-circle")
    plan = make_plan(scenario, "ra-smc", plant="mujoco")
    assert isinstance(plan.plant, MujocoPlant) and plan.plant_name == "mujoco"
    assert make_plan(scenario, "ra-smc").plant is None  # the scenario's own: eq. 3
    for kwargs, words in (
        ({"backend": "pil", "plant": "mujoco"}, "runs on --backend python or c, not pil"),
        ({"plant": "bullet"}, "unknown plant 'bullet' (choose from model, mujoco)"),
    ):
        with pytest.raises(FormationError) as err:
            make_plan(scenario, "ra-smc", **kwargs)  # type: ignore[arg-type]
        assert words in str(err.value) and "\n" not in str(err.value)
    kinematic = dataclasses.replace(scenario, model="kinematic")
    with pytest.raises(FormationError, match="of order 1"):
        make_plan(kinematic, "ra-smc", plant="mujoco")

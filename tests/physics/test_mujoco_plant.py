"""The team on MuJoCo (runtime/sim/plants): the MJCF, the torque mapping, the options, the
cross-check against eq. (3), formations held on physics, the stops physics adds."""

from __future__ import annotations

import builtins
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from runtime.base.errors import FormationError, InputFileError  # noqa: E402
from runtime.cli import main  # noqa: E402
from runtime.scenario.spec import load_scenario, parse_scenario, scenario_path  # noqa: E402
from runtime.sim.plants.mjcf import castor_offset, mujoco_options, team_mjcf  # noqa: E402
from runtime.sim.plants.mujoco import (  # noqa: E402
    import_mujoco,
    motor_torques,
    mujoco_team,
    wheel_torques,
)
from runtime.sim.simulate import Run, initial_state, simulate  # noqa: E402

#: The ideal robot of the cross-check: (almost) massless wheels without armature,
#: frictionless castors, wheels that do not slip (friction 10, MuJoCo's no-slip solver,
#: stiff contacts), motors that do not saturate, no pi; small wheels so that the
#: controller's accelerations do not tip it over.
IDEAL = """
[plant]
use = "mujoco"
[plant.mujoco]
wheel_mass = 1e-4
armature = 1e-7
wheel_radius = 0.005
wheel_friction = 10.0
castor_friction = 0.0
torque_limit = 1000.0
noslip_iterations = 20
contact_time = 0.002
disturbance = "none"
"""
#: Bound of the cross-check on |l_mujoco - l_eq3| over 5 s [m] (docs/physics.md): what is
#: left is the ideal robot's residual wheel inertia (about 1.5 % of m and 2 % of J, a
#: Delta of that size), the soft contacts' creep and MuJoCo's semi-implicit Euler against
#: RK4 (a lag of half a step); measured: `python tests/physics/test_mujoco_plant.py`.
CROSS_CHECK_BOUND = 1e-3


def _line_circle_steady(duration: float, extra: str) -> str:
    """line-circle without pi and Delta, starting at rest in its formation (the poses of
    the eq. (3) run at t = 10 s), so that no input exceeds what a wheel can transmit."""
    text = scenario_path("line-circle").read_text()
    text = re.sub(r"amplitude = [0-9.]+", "amplitude = 0.0", text)
    text = text.replace("low = -0.15\nhigh = 0.15", "low = 0.0\nhigh = 0.0")
    text = text.replace("duration = 20.0", f"duration = {duration}")
    for old, new in (
        ("[0.5, 0.0, { pi = 0.5 }]", "[-0.4198, -0.2716, -0.9966]"),
        ("[0.8, -0.4, 0.0]", "[-0.3319, -0.1557, -1.1322]"),
        ("[1.0, 0.5, { pi = 1.0 }]", "[-0.2193, -0.0836, -1.2065]"),
    ):
        text = text.replace(f"pose = {old}", f"pose = {new}")
    return text + extra


def cross_check() -> tuple[Run, Run]:
    """The ideal robot's 5 s and eq. (3)'s, from the same scenario."""
    scenario = parse_scenario(_line_circle_steady(5.0, IDEAL), str(scenario_path("line-circle")))
    physics = simulate(scenario, "ra-smc", progress=False)
    model = simulate(scenario, "ra-smc", progress=False, plant="model")
    return physics, model


def test_cross_check_ideal_robot_agrees_with_eq3() -> None:
    physics, model = cross_check()
    assert physics.plant == "mujoco" and model.plant == "model"
    assert physics.stop is None and model.stop is None
    assert physics.log.n_samples == model.log.n_samples == 5000
    gap = np.abs(physics.log.l - model.log.l).max()
    assert gap < CROSS_CHECK_BOUND
    assert gap > 0.0  # two different plants


def test_wheel_torques_give_the_nominal_force_and_torque() -> None:
    scenario = load_scenario("line-circle")
    opts = mujoco_options(scenario)
    U = np.array([[1.5, -0.3, 0.0], [2.0, 0.7, -40.0]])
    tau = wheel_torques(U, opts)
    rho, b = opts.wheel_radius, opts.track_width
    assert b is not None and opts.inertia is not None
    F = (tau[0] + tau[1]) / rho
    sigma = (tau[1] - tau[0]) / rho * b / 2.0
    np.testing.assert_allclose(F, opts.mass * U[0], rtol=1e-12)
    np.testing.assert_allclose(sigma, opts.inertia * U[1], rtol=1e-12, atol=1e-15)
    assert opts.inertia == pytest.approx(0.5 * 0.5 * 0.05**2)  # m r^2 / 2


def test_mjcf_has_the_true_mass_and_inertia_of_delta() -> None:
    mj = import_mujoco()
    scenario = load_scenario("line-circle")
    delta = np.array([[0.1, -0.05], [0.0, 0.0], [-0.15, 0.15]])
    model = mj.MjModel.from_xml_string(team_mjcf(scenario, delta))
    opts = mujoco_options(scenario)
    assert opts.inertia is not None
    for k, rid in enumerate(scenario.robot_ids):
        body = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, f"robot{rid}")
        assert model.body_subtreemass[body] == pytest.approx(opts.mass / (1 + delta[k, 0]))
        site = mj.mj_name2id(model, mj.mjtObj.mjOBJ_SITE, f"robot{rid}_measured")
        assert model.site_pos[site][0] == pytest.approx(castor_offset(scenario))
    assert model.nu == 2 * len(scenario.robot_ids)
    assert model.actuator_ctrlrange[0][1] == pytest.approx(opts.torque_limit)


def test_measured_state_is_the_state_set() -> None:
    scenario = load_scenario("line-circle")
    plant = mujoco_team(scenario, np.zeros((3, 2)))
    X0 = initial_state(scenario)
    X0[3:6, 1] = [0.2 * math.cos(0.0), 0.0, 0.5]  # follower 2 moving ahead and turning
    plant.reset(X0)
    np.testing.assert_allclose(plant.measure(), X0, atol=2e-4)


MIXED = """
name = "mixed-ll"
duration = 6.0
[leader]
id = 1
pose = [0.1732, -0.7631, 0.524]
v = 0.3
w = 0.5
[[followers]]
id = 2
pose = [-0.0166, -0.5338, 0.654]
desired = [0.3, { pi = 0.5 }]
leader = 1
[[followers]]
id = 3
pose = [0.3391, -0.455, 1.0434]
desired = [0.4, 0.4]
leader = [1, 2]
[plant]
use = "mujoco"
"""
#: A chain: each follower keeps 0.3 m to the robot before it.
CHAIN = """
name = "chain-four"
duration = 6.0
[leader]
id = 1
pose = [-0.3268, -0.7631, 0.524]
v = 0.3
w = 0.5
[[followers]]
id = 2
pose = [-0.5171, -0.5332, 0.6381]
desired = [0.3, { pi = 0.5 }]
leader = 1
[[followers]]
id = 3
pose = [-0.6494, -0.3126, 2.7457]
desired = [0.3, { pi = 0.5 }]
leader = 2
[[followers]]
id = 4
pose = [-0.7142, -0.5991, 2.9591]
desired = [0.3, { pi = 0.5 }]
leader = 3
[plant]
use = "mujoco"
"""


@pytest.mark.timeout(240)
@pytest.mark.parametrize("text", [MIXED, CHAIN], ids=["mixed-ll", "chain-four"])
def test_formations_hold_on_mujoco(text: str) -> None:
    """With eq. (30)'s Delta and eq. (31)'s pi as forces, from the formation's poses (the
    eq. (3) run's at t = 10 s) at rest."""
    scenario = parse_scenario(text, "<physics>")
    run = simulate(scenario, "ra-smc", progress=False)
    assert run.stop is None
    assert run.log.n_samples == 6000
    e = run.log.l - scenario.desired()[:, 0]
    rms = np.sqrt(np.mean(e**2, axis=0))
    assert np.all(rms <= 0.05), rms
    assert run.mjcf is not None and run.mjcf.count("<freejoint") == len(scenario.robot_ids)


def test_collision_stops_the_run_and_keeps_the_log() -> None:
    text = scenario_path("line-circle").read_text().replace("duration = 20.0", "duration = 2.0")
    # follower 3 starts with its body touching follower 2's (centres 0.09 m apart < 2 r)
    text = text.replace("pose = [1.0, 0.5, { pi = 1.0 }]", "pose = [0.89, -0.4, 0.0]")
    scenario = parse_scenario('plant = "mujoco"\n' + text, str(scenario_path("line-circle")))
    run = simulate(scenario, "ra-smc", progress=False)
    assert run.stop is not None and run.stop.reason.startswith("contact: robots 2 and 3 touch")
    assert 0 < run.log.n_samples < 2000
    assert np.all(np.isfinite(run.log.l))


def test_line_circle_on_mujoco_is_not_the_eq3_run() -> None:
    scenario = parse_scenario(
        scenario_path("line-circle").read_text().replace("duration = 20.0", "duration = 0.2"),
        str(scenario_path("line-circle")),
    )
    physics = simulate(scenario, "ra-smc", progress=False, plant="mujoco")
    model = simulate(scenario, "ra-smc", progress=False)
    n = min(physics.log.n_samples, model.log.n_samples)
    assert n > 100
    np.testing.assert_array_equal(physics.log.q[0], model.log.q[0])  # the same start
    assert np.abs(physics.log.q[:n] - model.log.q[:n]).max() > 1e-3
    assert physics.cost is not None and physics.cost["plant_s"] > 0


def test_bad_options_name_the_file_and_key() -> None:
    base = scenario_path("line-circle").read_text()
    with pytest.raises(InputFileError, match=r"plant\.mujoco\.wheel_radius"):
        parse_scenario(base + "\n[plant.mujoco]\nwheel_radius = -1.0\n", "x.toml")
    with pytest.raises(InputFileError, match=r"plant\.mujoco\.tyre"):
        parse_scenario(base + "\n[plant.mujoco]\ntyre = 1.0\n", "x.toml")
    with pytest.raises(InputFileError, match=r"plant\.mujoco\.timestep"):
        parse_scenario(base + "\n[plant.mujoco]\ntimestep = 3e-4\n", "x.toml")
    with pytest.raises(InputFileError, match=r"plant"):
        parse_scenario('plant = "bullet"\n' + base, "x.toml")
    scenario = parse_scenario(base + "\n[plant.mujoco]\nsubsteps = 4\n", "x.toml")
    assert scenario.plant == "mujoco"
    assert mujoco_options(scenario).timestep == pytest.approx(2.5e-4)


def test_without_mujoco_the_plant_is_refused_in_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    real_import = builtins.__import__

    def no_mujoco(name: str, *args: object, **kwargs: object) -> object:
        if name == "mujoco":
            raise ImportError("no mujoco")
        return real_import(name, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(builtins, "__import__", no_mujoco)
    with pytest.raises(FormationError) as err:
        import_mujoco()
    message = str(err.value)
    assert "\n" not in message and "pip install mujoco==" in message


if __name__ == "__main__":  # docs/physics.md: the cross-check's numbers
    physics, model = cross_check()
    gap = np.abs(physics.log.l - model.log.l).max(axis=0)
    psi = np.abs(physics.log.psi - model.log.psi).max(axis=0)
    print(f"max |l on MuJoCo - l of the model| per follower [m]: {gap[0]:.2e} {gap[1]:.2e}")
    print(f"max |psi on MuJoCo - psi of the model| per follower [rad]: {psi[0]:.2e} {psi[1]:.2e}")
    print(f"bound [m]: {CROSS_CHECK_BOUND:.0e}")


def test_cli_writes_the_mjcf_beside_the_logs_and_exports_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mj = import_mujoco()
    out = tmp_path / "run"
    argv = ["simulate", "line-circle", "--plant", "mujoco", "--controller", "ra-smc"]
    assert main([*argv, "--duration", "0.1", "--no-figures", "--out", str(out)]) == 0
    xml = out / "line-circle-mujoco.xml"
    assert (out / "log-ra-smc.npz").is_file() and xml.is_file()
    assert mj.MjModel.from_xml_path(str(xml)).nu == 6
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["runs"]["ra-smc"]["plant"] == "mujoco"
    exported = tmp_path / "team.xml"
    assert main(["export-mjcf", "line-circle", "--out", str(exported)]) == 0
    assert exported.read_text() == xml.read_text()  # the same team, the same Delta
    assert main(["export-mjcf", "line-circle", "--out", str(exported)]) != 0
    capsys.readouterr()
    assert main(["export-mjcf", "line-circle", "--options"]) == 0
    assert "torque_limit = 0.04" in capsys.readouterr().out


def test_dc_motor_model_and_torque_limit() -> None:
    scenario = parse_scenario(
        scenario_path("line-circle").read_text()
        + "\n[plant.mujoco]\nmotor = true\ntorque_limit = 0.5\n",
        "motor.toml",
    )
    opts = mujoco_options(scenario)  # k_t = k_e = 0.02, R = 2 ohm, 6 V
    asked = np.array([[0.01, 0.2], [-0.01, 0.05]])
    omega = np.array([[0.0, 10.0], [100.0, -50.0]])
    tau = motor_torques(asked, omega, opts)
    # within the voltage limit the driver gives what is asked:
    # V = R tau / k_t + k_e omega = 1.0, 20.2 (clipped to 6), 1.0, 4.0 V
    assert tau[0, 0] == pytest.approx(0.01) and tau[1, 0] == pytest.approx(-0.01)
    assert tau[1, 1] == pytest.approx(0.05)
    assert tau[0, 1] == pytest.approx(0.02 * (6.0 - 0.02 * 10.0) / 2.0)  # 0.058 N m
    capped = motor_torques(np.array([[5.0], [-5.0]]), np.zeros((2, 1)), opts)
    np.testing.assert_allclose(capped, [[0.06], [-0.06]])  # 6 V at stall: k_t V / R
    plain = dataclasses.replace(opts, motor=False)
    np.testing.assert_allclose(motor_torques(np.array([[5.0], [-0.1]]), omega[:, :1], plain),
                               [[0.5], [-0.1]])  # fmt: skip

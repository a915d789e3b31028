"""The team on MuJoCo in C (runtime/sim/plants/mujoco_c.py) against the Python loop over
the same plant (runtime/sim/backends/python.py): the same mj_step sequence on the same
MJCF, the C backend's controller (the Python backend's bits), the same arithmetic around
MuJoCo, so every logged array is the same, bit for bit, and so is every stop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from runtime.scenario.spec import Scenario, parse_scenario, scenario_path  # noqa: E402
from runtime.sim.simulate import Run, simulate  # noqa: E402
from tests.physics.test_mujoco_plant import MIXED  # noqa: E402

#: line-circle at rest in its formation (the poses of the eq. 3 run at t = 10 s), with
#: eq. (30)'s Delta and eq. (31)'s pi as forces.
STEADY = (
    ("[0.5, 0.0, { pi = 0.5 }]", "[-0.4198, -0.2716, -0.9966]"),
    ("[0.8, -0.4, 0.0]", "[-0.3319, -0.1557, -1.1322]"),
    ("[1.0, 0.5, { pi = 1.0 }]", "[-0.2193, -0.0836, -1.2065]"),
)


def _line_circle(duration: float, poses: tuple = STEADY, options: str = "") -> Scenario:
    """line-circle on MuJoCo for ``duration`` s from ``poses``, ``options`` its
    ``[plant.mujoco]``."""
    text = scenario_path("line-circle").read_text()
    text = text.replace("duration = 20.0", f"duration = {duration}")
    for old, new in poses:
        text = text.replace(f"pose = {old}", f"pose = {new}")
    plant = f'\n[plant]\nuse = "mujoco"\n[plant.mujoco]\n{options}\n'
    return parse_scenario(text + plant, str(scenario_path("line-circle")))


def _both(scenario: Scenario) -> tuple[Run, Run]:
    python = simulate(scenario, "ra-smc", progress=False, backend="python")
    c = simulate(scenario, "ra-smc", progress=False, backend="c")
    return python, c


def _assert_same(python: Run, c: Run) -> None:
    assert python.plant == c.plant == "mujoco"
    assert python.stop == c.stop and python.completed == c.completed
    assert python.log.n_samples == c.log.n_samples > 0
    a, b = python.log.arrays(), c.log.arrays()
    assert set(a) == set(b)
    for name in a:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), name
    assert python.mjcf == c.mjcf


@pytest.mark.timeout(120)
def test_the_c_loop_logs_the_python_loops_numbers() -> None:
    python, c = _both(_line_circle(1.0))
    assert python.stop is None and python.log.n_samples == 1000
    _assert_same(python, c)
    assert c.cost is not None
    assert 0.0 < c.cost["physics_s"] <= c.cost["plant_s"] <= c.cost["total_s"]


@pytest.mark.timeout(120)
def test_the_c_loop_stops_where_the_python_loop_does() -> None:
    """Follower 3 starts with its body against follower 2's: a contact stop."""
    touching = (("[1.0, 0.5, { pi = 1.0 }]", "[0.89, -0.4, 0.0]"),)
    python, c = _both(_line_circle(1.0, touching))
    assert python.stop is not None and python.stop.reason.startswith("contact: robots 2 and 3")
    _assert_same(python, c)


@pytest.mark.timeout(120)
def test_the_c_loop_with_the_motor_model_and_a_mixed_ll_team() -> None:
    _assert_same(*_both(_line_circle(0.5, options="motor = true\nsubsteps = 2")))
    mixed = parse_scenario(MIXED.replace("duration = 6.0", "duration = 0.5"), "<physics>")
    _assert_same(*_both(mixed))


@pytest.mark.timeout(120)
def test_the_papers_line_circle_on_mujoco_stops_in_its_transient() -> None:
    """docs/physics.md: from §4.1's poses the default robot cannot follow the transient
    the paper's gains ask for; followers 2 and 3 meet within the first three seconds,
    the log and the MJCF kept up to there."""
    scenario = _line_circle(20.0, poses=())
    run = simulate(scenario, "ra-smc", progress=False, backend="c")
    assert run.stop is not None and run.stop.reason == "contact: robots 2 and 3 touch"
    assert 1.0 < run.stop.time < 3.0
    assert run.log.n_samples == round(run.stop.time / scenario.controller_period)
    assert run.mjcf is not None and "robot3_chassis" in run.mjcf


@pytest.mark.timeout(120)
def test_the_plants_c_compiles_strictly(tmp_path: Path) -> None:
    """The C loop's plant (templates/csim/mujoco_plant.c.jinja, beside CasADi's C of the team
    step and the measurement): ISO C99, no warnings."""
    from runtime.ccode.compiler import find_compiler, run_compiler
    from runtime.sim.plan import make_plan
    from runtime.sim.plants.mujoco_c import extension, inputs_function

    plan = make_plan(_line_circle(0.1), "ra-smc", backend="c")
    ext = extension(plan.plant._measure.function, inputs_function(plan))  # type: ignore[union-attr]
    for name, text in ext.files:
        (tmp_path / name).write_text(text)
    system = ext.flags[ext.flags.index("-isystem") + 1]
    cc = find_compiler("gcc")
    for unit in ("team_plant.c",):
        run_compiler(
            [cc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-fsyntax-only",
             "-I", str(tmp_path), "-isystem", system, str(tmp_path / unit)],
            f"{cc}: {unit}",
        )  # fmt: skip

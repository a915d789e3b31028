"""The Robotarium: the exported experiment in a fresh venv of the testbed's packages only,
the scenarios that do not fit refused, and our controller on the Robotarium's simulator
(``--plant robotarium``) giving the experiment's very poses."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
import venv
from pathlib import Path

import numpy as np
import pytest

from runtime.base.errors import FormationError
from runtime.cli import main
from runtime.export import robotarium_loop as lim
from runtime.export.robotarium import export_robotarium
from runtime.export.robotarium_record import compare_run, read_record, record_rms
from runtime.export.robotarium_run import run_in_own_process

ROOT = Path(__file__).resolve().parents[2]
#: what the testbed's Python has, at this project's pins
TESTBED = ("numpy", "scipy", "matplotlib", "cvxopt", "robotarium_python_simulator")


def _pins() -> list[str]:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    deps = data["project"]["dependencies"] + data["project"]["optional-dependencies"]["test"]
    pins = {re.split("[=<>]", d)[0].lower().replace("-", "_"): d for d in deps}
    return [pins[name] for name in TESTBED]


@pytest.fixture(scope="session")
def testbed_python(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv holding only the testbed's packages (pinned), built once a session."""
    where = tmp_path_factory.mktemp("testbed-venv")
    venv.EnvBuilder(with_pip=True).create(where)
    python = where / "bin" / "python"
    proc = subprocess.run(
        [
            str(python),
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-compile",
            "--disable-pip-version-check",
        ]
        + _pins(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return python


def _run_experiment(python: Path, folder: Path, *args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "PYTHONPATH")}
    env["MPLBACKEND"] = "Agg"
    return subprocess.run(
        [str(python), "main.py", *args], cwd=folder, capture_output=True, text=True,
        timeout=300, env=env,
    )  # fmt: skip


@pytest.mark.timeout(900)
def test_the_exported_experiment_runs_clean_in_the_testbeds_environment(
    testbed_python: Path, tmp_path: Path
) -> None:
    out = tmp_path / "exp"
    assert main(["export-robotarium", "robotarium-line-circle", "--out", str(out)]) == 0
    proc = _run_experiment(testbed_python, out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "No errors in your simulation!" in proc.stdout
    rec = read_record(out / "formation_record.npz")
    assert rec["poses"].shape == (2000, 3, 3)  # >= 60 s of testbed time
    rms_l, _ = record_rms(rec)
    assert np.all(rms_l <= 0.02), rms_l
    assert np.all(rec["codes"] == 0)
    # the commands sent are inside the wheel limit, the filter did act in the transient
    assert np.max(lim.wheel_load(rec["u_sent"].transpose(1, 0, 2).reshape(2, -1))) <= 0.95 + 1e-12
    assert 0 < np.count_nonzero(rec["wheel_limited"]) < 200


@pytest.mark.timeout(900)
def test_the_robotarium_plant_gives_the_experiments_poses(
    testbed_python: Path, tmp_path: Path
) -> None:
    """A 6.6 s copy of robotarium-triangle: the exported module in the testbed's venv and
    the CasADi controller on the simulator here give the same poses."""
    text = (ROOT / "runtime/scenarios/robotarium-triangle.toml").read_text(encoding="utf-8")
    short = tmp_path / "short.toml"
    short.write_text(text.replace("duration = 66.0", "duration = 6.6"), encoding="utf-8")
    export_robotarium(short, tmp_path / "exp")
    proc = _run_experiment(testbed_python, tmp_path / "exp", "--headless")
    assert "No errors in your simulation!" in proc.stdout, proc.stderr[-2000:]
    summary = run_in_own_process(short, tmp_path / "plant.npz", timeout=300)
    assert summary["steps"] == 200 and summary["stop"] is None
    a = read_record(tmp_path / "exp" / "formation_record.npz")
    b = read_record(tmp_path / "plant.npz")
    assert np.max(np.abs(a["poses"] - b["poses"])) <= 1e-9
    assert np.max(np.abs(a["final_poses"] - b["final_poses"])) <= 1e-9
    assert np.max(np.abs(a["poses"][-1] - a["poses"][0])) > 0.3  # the team did move
    cmp = compare_run(tmp_path / "plant.npz", short)
    assert cmp.steps == 200 and len(cmp.sim_rms_l) == 2


def test_line_circle_is_refused_naming_the_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    rc = main(["export-robotarium", "line-circle", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "linear speed |v| <= 0.2 m/s" in err[0] and "0.5 m/s" in err[0]
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("change", "limit"),
    [
        (("v = 0.14", "v = 0.19"), "wheel speed"),
        (
            ("dt = 0.033\ncontroller_period = 0.033", "dt = 0.0165\ncontroller_period = 0.0165"),
            "controller period",
        ),
        (('model = "kinematic"', 'model = "paper"'), "velocity commands"),
        (("pose = [0.7, 0.0,", "pose = [1.55, 0.0,"), "start inside the arena"),
        (("desired = [0.5, { pi = 0.5 }]", "desired = [0.5, { pi = -0.5 }]"), "formation inside"),
        (("pose = [0.35, -0.15,", "pose = [0.7, 0.05,"), "start centres"),
    ],
)
def test_scenarios_outside_the_limits_are_refused(
    tmp_path: Path, change: tuple[str, str], limit: str
) -> None:
    text = (ROOT / "runtime/scenarios/robotarium-line-circle.toml").read_text(encoding="utf-8")
    assert change[0] in text
    path = tmp_path / "s.toml"
    path.write_text(text.replace(change[0], change[1]), encoding="utf-8")
    with pytest.raises(FormationError, match=re.escape(limit)):
        export_robotarium(path, tmp_path / "out")


def test_the_shipped_scenarios_fit_and_run_at_least_60_s(tmp_path: Path) -> None:
    for name in ("robotarium-line-circle", "robotarium-triangle"):
        res = export_robotarium(name, tmp_path / name)
        assert res.steps * lim.TIME_STEP >= 60.0
        assert set(res.files) == {"main.py", "fsmc_kinematic.py", "formation_loop.py", "README.md"}


def test_the_command_filter_keeps_every_robot_inside_the_limits() -> None:
    rng = np.random.default_rng(3)
    U = rng.normal(0.0, 2.0, (2, 400))
    poses = np.vstack(
        [rng.uniform(-1.6, 1.6, 400), rng.uniform(-1, 1, 400), rng.uniform(-4, 4, 400)]
    )
    V, wheels, arena = lim.limit_commands(U, poses)
    dxdd = np.vstack([(2 * V[0] - lim.BASE_LENGTH * V[1]), (2 * V[0] + lim.BASE_LENGTH * V[1])])
    assert np.all(np.abs(dxdd) / (2 * lim.WHEEL_RADIUS) <= 0.95 * lim.MAX_WHEEL + 1e-9)
    assert wheels.any() and arena.any()
    # a scaled command keeps its curvature, a guarded one only turns
    k = np.flatnonzero(wheels & ~arena)[0]
    assert V[1, k] / V[0, k] == pytest.approx(U[1, k] / U[0, k])
    assert np.all(V[0, arena] == 0.0)
    nxt = poses[:2] + lim.TIME_STEP * V[0] * np.vstack([np.cos(poses[2]), np.sin(poses[2])])
    inside = (np.abs(poses[0]) < 1.6 - lim.ARENA_MARGIN) & (
        np.abs(poses[1]) < 1.0 - lim.ARENA_MARGIN
    )
    assert np.all(np.abs(nxt[0, inside]) <= 1.6) and np.all(np.abs(nxt[1, inside]) <= 1.0)


def test_a_missing_simulator_is_refused_with_the_install_command(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import runtime.sim.plants.robotarium as plant

    monkeypatch.setitem(sys.modules, "rps.robotarium", None)
    with pytest.raises(FormationError, match="pip install"):
        plant.RobotariumPlant()


def test_names_reach_the_generated_python_escaped(tmp_path: Path) -> None:
    """Past the scenario file's own check of names: a scenario named with quotes, a
    newline and code; main.py and the module parse, the name round-trips as data, and
    importing the module runs nothing of it."""
    import ast
    import dataclasses

    from runtime.scenario.spec import load_scenario

    name = "x\"\"\"\n__import__('os').system('touch SENT')  # '''"
    sc = dataclasses.replace(load_scenario("robotarium-line-circle"), name=name)
    out = tmp_path / "exp"
    export_robotarium(sc, out)
    for fname in ("main.py", "fsmc_kinematic.py"):
        tree = ast.parse((out / fname).read_text(encoding="utf-8"))
        consts = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)]
        assert name in consts, fname
        calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
        assert not any(getattr(c.func, "attr", "") == "system" for c in calls), fname
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; sys.path.insert(0, '.'); import fsmc_kinematic"],
        cwd=out, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert not list(tmp_path.rglob("SENT"))

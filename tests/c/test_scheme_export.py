"""``formation export-c`` of the l-l scheme and of first-order models.

The export of ``generated/l-l`` (gains of ll-triangle) and ``generated/kinematic``
(line-circle's) builds with its own Makefile (the strict flags), its self-test passes
(golden vectors from the Python backend's closed loop of that model, every return code,
the l-l singular set and distances), its example runs, and its ``fsmc_replay`` replays a
closed loop of the Python backend: ``u``, ``s`` and ``d_hat`` bit for bit in double, and the
Python ``fsmc_step`` (:func:`runtime.export.reference.fsmc_reference_step`) to
1e-9.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from runtime.base.errors import FormationError
from runtime.cli import main
from runtime.export import export_c, make, parse_replay, replay_text
from runtime.export.golden import closed_loop_inputs, golden_vectors
from runtime.fsmc.defaults import controller_defaults
from runtime.fsmc.model import load_controller_model
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate, with_overrides

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

#: model -> (its default scenario, the index of the follower the export is for)
MODELS = {"kinematic": ("line-circle", 0), "l-l": ("ll-triangle", 1)}
REALS = [pytest.param("double"), pytest.param("float", marks=pytest.mark.slow)]


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    root = tmp_path_factory.mktemp("scheme-export")
    made: dict[tuple[str, str], object] = {}

    def get(model: str, real: str):
        if (model, real) not in made:
            made[(model, real)] = export_c(root / f"{model}-{real}", model=model, real=real)
        return made[(model, real)]

    return get


def _golden_line(output: str) -> tuple[int, int, float, float]:
    line = next(ln for ln in output.splitlines() if ln.startswith("golden:"))
    steps = int(line.split()[1])
    compared = int(line.split("(")[1].split()[0])
    err_u, err_theta = (
        float(v) for v in line.split("error u ")[1].split(" (")[0].split(", Theta ")
    )
    return steps, compared, err_u, err_theta


@pytest.mark.parametrize("real", REALS)
@pytest.mark.parametrize("model", list(MODELS))
def test_the_export_checks_itself(exports, model, real):
    result = exports(model, real)
    assert result.verified and result.scenario == MODELS[model][0]
    steps, compared, err_u, err_theta = _golden_line(result.selftest_output)
    assert steps == 250 and compared >= 240
    if real == "double":  # the C is the Python step, operation for operation
        assert err_u == 0.0 and err_theta == 0.0
    else:
        assert err_u <= 2e-3 and err_theta <= 2e-3
    assert result.selftest_output.rstrip().endswith(" 0 failed")
    selftest = (result.out_dir / "fsmc_selftest.c").read_text()
    data = (result.out_dir / "fsmc_selftest_data.h").read_text()
    follower = load_scenario(MODELS[model][0]).followers[MODELS[model][1]].id
    assert f"closed loop {MODELS[model][0]}, follower {follower}, 250 steps" in data
    if model == "l-l":
        assert "#define FSMC_GOLDEN_REF (FSMC_N_REFS * FSMC_STATE_SIZE)" in data
        assert '"castor collinear with i and j"' in selftest
        assert '"coincident with robot j"' in selftest and '"l_jk^d = r"' in selftest
    else:
        assert "#define FSMC_STATE_SIZE 3" in (result.out_dir / "fsmc_controller.h").read_text()
        assert "same velocity" not in selftest  # a pose has no velocity
    readme = (result.out_dir / "README.md").read_text()
    assert "beyond the paper" in readme and "FSMC_N_REFS" in readme


@pytest.mark.parametrize("model", list(MODELS))
def test_the_replay_gives_the_python_closed_loop(exports, model, tmp_path):
    out = exports(model, "double").out_dir
    make(out, "replay", "example", build="b")
    assert subprocess.run([str(out / "b" / "fsmc_example")], timeout=60).returncode == 0
    scenario, f = MODELS[model]
    sc = with_overrides(load_scenario(scenario), duration=0.3)
    run = simulate(sc, sc.controller.variant, progress=False, model=model if f == 0 else None)
    log = run.log
    states = log.states if model == "l-l" else log.q
    refs = [int(sc.leader_indices()[f])]
    if model == "l-l":
        refs.append(int(sc.second_leader_indices()[f]))
    leader = np.hstack([states[:, r].reshape(log.n_samples, -1) for r in refs])
    follower = states[:, f + 1].reshape(log.n_samples, -1)
    desired = np.tile(log.desired[f], (log.n_samples, 1))
    text = replay_text(leader, follower, desired, np.zeros((log.n_samples, 2 * len(refs))))
    proc = subprocess.run(
        [str(out / "b" / "fsmc_replay")], input=text, capture_output=True, text=True, check=True
    )
    rep = parse_replay(proc.stdout, 625)
    assert rep.codes.size == log.n_samples and np.all(rep.codes == 0)
    np.testing.assert_array_equal(rep.u, log.u[:, f])
    np.testing.assert_array_equal(rep.s, log.s[:, f])
    np.testing.assert_array_equal(rep.d_hat, log.d_hat[:, f])


@pytest.mark.parametrize("model", list(MODELS))
def test_the_golden_vectors_are_the_closed_loop_through_the_python_fsmc_step(model):
    scenario, f = MODELS[model]
    sc = load_scenario(scenario)
    fns = load_controller_model(model, any_scheme=True)
    if model == "kinematic":
        sc = dataclasses.replace(sc, model="kinematic")
    defaults = controller_defaults(sc, ll=model == "l-l")
    golden = golden_vectors(defaults, fns, 40)
    assert np.all(golden.codes == 0)
    inputs = closed_loop_inputs(sc, 40, fns=fns)
    np.testing.assert_array_equal(golden.inputs.leader, inputs.leader)
    run = simulate(with_overrides(sc, duration=0.04), sc.controller.variant, progress=False)
    np.testing.assert_array_equal(golden.u, run.log.u[:40, f])
    size = 6 if model == "l-l" else 3
    assert inputs.leader.shape == (40, size * (2 if model == "l-l" else 1))
    assert inputs.follower.shape == (40, size)
    assert fns.castor_offset(0.05) is None  # the castor on the rim, as the paper's


def test_the_scenario_must_fit_the_model(tmp_path, capsys):
    with pytest.raises(FormationError, match="no follower of the l-l scheme"):
        export_c(tmp_path / "a", model="l-l", scenario="line-circle", verify=False)
    # a model of the scenario's scheme replaces the scenario's own, as simulate --model does
    res = export_c(tmp_path / "b", model="kinematic", scenario="line-circle", verify=False)
    assert (res.model, res.scenario) == ("kinematic", "line-circle")
    assert (
        "| order | 1: velocities as inputs (eq. 1) |" in (tmp_path / "b" / "README.md").read_text()
    )
    assert main(["export-c", "--model", "l-l", "--scenario", "line-sine", "--out",
                 str(tmp_path / "c"), "--no-verify"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "no follower of the l-l scheme" in err and "ll-triangle" in err
    assert sorted(p.name for p in Path(tmp_path).iterdir()) == ["b"]

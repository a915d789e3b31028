"""The truncated compensator (``[fuzzy] truncate``, docs/truncation.md) in the exports.

``formation export-c`` of a scenario with ``truncate = 2`` builds with the strict flags in
float and double and passes its self-test, whose golden vectors come from the runtime's
truncated step; ``formation export-py`` of it replays the closed-loop golden vectors to
1e-12, so the NumPy module computes the truncated controller too.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from runtime.export import export as ex
from runtime.export.golden import closed_loop_inputs, golden_vectors
from runtime.export.py_export import export_py, load_module
from runtime.scenario.spec import SCENARIO_DIR


def _scenario(tmp: Path) -> Path:
    text = (SCENARIO_DIR / "line-circle.toml").read_text()
    path = tmp / "line-circle-t2.toml"
    path.write_text(text.replace('name = "line-circle"', 'name = "line-circle-t2"') +
                    "\n[fuzzy]\ntruncate = 2\n")  # fmt: skip
    return path


@pytest.mark.timeout(180)
@pytest.mark.parametrize("real", ["float", "double"])
def test_export_c_of_a_truncated_scenario_builds_and_passes_its_selftest(tmp_path, real):
    result = ex.export_c(tmp_path / "out", scenario=_scenario(tmp_path), real=real)
    assert result.verified
    header = (result.out_dir / "fsmc_controller.h").read_text()
    assert "#define FSMC_N_KEEP 2\n" in header and "#define FSMC_N_RULES 625\n" in header
    assert "fsmc_update_kept" in (result.out_dir / "fsmc_controller.c").read_text()


@pytest.mark.timeout(180)
def test_export_py_of_a_truncated_scenario_replays_the_golden_vectors(tmp_path):
    scen = _scenario(tmp_path)
    res = export_py(tmp_path / "py", scenario=scen)
    mod = load_module(tmp_path / "py" / f"{res.module}.py")
    _, _, fns, defaults = ex.resolve_controller(None, scen)
    assert defaults.fuzzy.n_active == 16
    golden = golden_vectors(defaults, fns, 300, source=closed_loop_inputs)
    assert np.all(golden.codes == 0) and np.max(np.abs(golden.theta)) > 1.0
    assert np.count_nonzero(golden.theta[:, 0]) < 625  # only kept rules ever adapted
    ctrl = mod.Controller()
    inp = golden.inputs
    for k in range(inp.n_steps):
        r = ctrl.step(inp.leader[k], inp.follower[k], inp.desired[k], inp.leader_inputs[k])
        assert r.code == 0
        for got, want in ((r.u, golden.u[k]), (r.s, golden.s[k]), (r.d_hat, golden.d_hat[k])):
            assert np.max(np.abs(got - want)) <= 1e-12
    assert np.max(np.abs(ctrl.theta - golden.theta)) <= 1e-12

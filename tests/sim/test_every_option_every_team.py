"""Every option on every team: a mixed l-psi / l-l team and a first-order team under
sensing noise, a delayed lossy link and input bounds give the same logs, bit for bit, on
``formation simulate --backend python`` and ``--backend c`` (docs/run-plan.md); on
``--backend pil`` within PIL's tolerance (tests/pil/test_every_team.py)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from runtime.cli import main
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate, with_overrides
from tests.sim.teams import KINEMATIC, MIXED, write

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


#: Every array of the log (runtime/team/log.py) the two backends fill.
LOGGED = (
    "t", "q", "dq", "l", "psi", "s", "u", "d", "d_hat", "theta_norm", "u_leader",
    "l_seen", "psi_seen", "x_seen", "leader_seen", "u_plant", "at_limit", "lost",
)  # fmt: skip


def _npz(path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.timeout(300)
def test_the_mixed_team_with_every_imperfection_is_bit_identical_on_python_and_c(tmp_path, capsys):
    path = write(tmp_path, MIXED, "mixed")
    logs = {}
    for backend in ("python", "c"):
        out = tmp_path / backend
        argv = ["simulate", str(path), "--controller", "ra-smc", "--backend", backend]
        assert main([*argv, "--no-figures", "--json", "--out", str(out)]) == 0
        logs[backend] = _npz(out / "log-ra-smc.npz")
    capsys.readouterr()
    py, c = logs["python"], logs["c"]
    assert set(py) == set(c)
    floats = [k for k in py if py[k].dtype.kind == "f"]
    assert {"l", "psi", "u", "d_hat", "theta_norm", "l_seen", "x_seen", "u_plant"} <= set(floats)
    for k in floats:
        np.testing.assert_array_equal(py[k], c[k], err_msg=k)
    assert py["l"].shape == (1000, 3)
    # the options are in force: noise on what the controllers see, messages lost,
    # inputs clipped, and the two l-l followers' rows hold two distances
    assert 1e-4 < float(np.max(np.abs(py["l_seen"] - py["l"]))) < 0.1
    assert float(np.min(py["lost"][-1])) > 20
    assert float(np.sum(py["at_limit"])) > 100
    assert np.all(py["psi"][:, 1:] > 0.05)  # l_jk, a distance, of followers 3 and 4


@pytest.mark.timeout(300)
@pytest.mark.parametrize("variant", ["ra-smc", "ra-smc-ff"])
def test_a_first_order_team_with_noise_and_a_lossy_link_is_bit_identical(tmp_path, variant):
    sc = with_overrides(load_scenario(write(tmp_path, KINEMATIC, "kinematic")), duration=0.5)
    py = simulate(sc, variant, progress=False).log
    c = simulate(sc, variant, progress=False, backend="c").log
    assert py.n_samples == c.n_samples == 500
    for name in LOGGED:
        np.testing.assert_array_equal(getattr(py, name), getattr(c, name), err_msg=name)
    assert float(np.max(np.abs(py.l_seen - py.l))) > 1e-4 and float(py.lost[-1].min()) > 25

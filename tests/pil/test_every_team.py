"""Every option on every team on the PIL backend: the mixed l-psi / l-l team and the
first-order team of ``tests/sim/teams.py`` (sensing noise, a delayed lossy link, input
bounds) with their controllers on the emulated Cortex-M4 agree with the double Python
backend within PIL's tolerance (docs/pil.md, "Every team"): ``l``, ``psi`` and what the
controllers saw of them within 1e-5, every other float array of the log within
``1e-4 (1 + max |x|)``, the same ``at_limit`` flags, the same losses."""

from __future__ import annotations

import numpy as np
import pytest

from runtime.cli import main
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate, with_overrides
from tests.pil.conftest import TOOLS, need
from tests.sim.teams import KINEMATIC, MIXED, write

#: The simulated time of a PIL run here [s].
SHORT = 0.3
#: Within 1e-5 (m, rad): the distances and angles, true and as seen.
CLOSE = ("l", "psi", "l_seen", "psi_seen")


def agree_within_pil_tolerance(pil: dict[str, np.ndarray], py: dict[str, np.ndarray]) -> None:
    """docs/pil.md's tolerance of a float controller on the target against the Python
    backend in double, over a short run."""
    assert set(pil) == set(py)
    for k, want in py.items():
        got = pil[k]
        assert got.shape == want.shape, k
        if want.dtype.kind != "f":
            continue
        if k in ("at_limit", "lost"):
            np.testing.assert_array_equal(got, want, err_msg=k)
            continue
        bound = 1e-5 if k in CLOSE else 1e-4 * (1.0 + float(np.max(np.abs(want))))
        assert float(np.max(np.abs(got - want))) <= bound, k


def _npz(path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.timeout(600)
def test_the_mixed_team_with_every_imperfection_on_pil_agrees_with_python(tmp_path, capsys):
    need(*TOOLS)
    path = write(tmp_path, MIXED, "mixed")
    logs = {}
    for backend in ("python", "pil"):
        out = tmp_path / backend
        argv = ["simulate", str(path), "--controller", "ra-smc", "--backend", backend]
        argv += ["--duration", str(SHORT), "--no-figures", "--json", "--out", str(out)]
        assert main(argv) == 0
        logs[backend] = _npz(out / "log-ra-smc.npz")
    capsys.readouterr()
    py, pil = logs["python"], logs["pil"]
    assert py["l"].shape == (300, 3)
    agree_within_pil_tolerance(pil, py)
    # the options are in force on the target's run too
    assert 1e-4 < float(np.max(np.abs(pil["l_seen"] - pil["l"])))
    assert float(np.max(pil["lost"][-1])) > 0 and float(np.sum(pil["at_limit"])) > 10
    assert np.all(pil["psi"][:, 1:] > 0.05)  # l_jk of the two l-l followers


@pytest.mark.timeout(600)
def test_a_first_order_team_with_noise_and_a_lossy_link_on_pil_agrees_with_python(tmp_path):
    need(*TOOLS)
    sc = with_overrides(load_scenario(write(tmp_path, KINEMATIC, "kinematic")), duration=SHORT)
    runs = {b: simulate(sc, "ra-smc", progress=False, backend=b) for b in ("python", "pil")}
    assert all(r.completed for r in runs.values())
    py, pil = (runs[b].log.arrays() for b in ("python", "pil"))
    agree_within_pil_tolerance(pil, py)
    assert float(np.max(np.abs(pil["l_seen"] - pil["l"]))) > 1e-4
    assert float(pil["lost"][-1].min()) > 10

"""The lateral-damping model option through the runtime (model ``paper-damped``).

``[robot] lateral_damping = c`` adds ``-c v_perp`` across the wheels to eq. (3); the
generated plant (``generated/paper-damped/``) carries it into both backends. Checked
here from the logged motion alone (v_perp computed from the logged rates and heading):

- without damping (the paper's model) the followers' lateral velocity is the running
  integral of pi_perp and drifts (derive/lateral_slip.py);
- with c = 10 1/s it is a first-order lag of pi_perp: |v_perp| stays below
  max|pi_perp| / c plus the decay of the start-up value;
- the Python and C backends give the same log bit for bit on the damped model.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from runtime.model.functions import load_model_functions
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate

C_DAMPING = 10.0  # derive/models/paper-damped.toml


def _scenario(model: str, duration: float):
    return dataclasses.replace(load_scenario("line-circle"), model=model, duration=duration)


def _v_perp(log) -> np.ndarray:
    """(n, N) lateral velocity of every robot, from the logged rates and headings."""
    th = log.q[:, :, 2]
    return -log.dq[:, :, 0] * np.sin(th) + log.dq[:, :, 1] * np.cos(th)


@pytest.fixture(scope="module")
def runs():
    out = {}
    for model in ("paper", "paper-damped"):
        sc = _scenario(model, 20.0)
        out[model] = simulate(sc, "ra-smc", load_model_functions(model), progress=False)
    return out


def test_damping_bounds_the_lateral_velocity(runs):
    paper, damped = runs["paper"], runs["paper-damped"]
    assert paper.completed and damped.completed
    vp_paper = np.abs(_v_perp(paper.log))
    vp_damped = np.abs(_v_perp(damped.log))
    # eq. (31): |pi_perp| <= |pi_x| + |pi_y| <= 2 * 0.5 (leader), 2 * 0.2 (followers)
    bound = np.array([1.0, 0.4, 0.4]) / C_DAMPING
    late = damped.log.t >= 1.0  # after ten time constants of the start-up transient
    assert np.all(vp_damped[late] <= bound * 1.05)
    # the undamped slip is far larger than the damped one over the same 20 s
    assert np.max(vp_paper[late]) > 3.0 * np.max(vp_damped[late])


def test_damping_does_not_spoil_the_formation(runs):
    damped = runs["paper-damped"]
    half = damped.log.t >= 10.0
    e_l = damped.log.l[half] - damped.log.desired[:, 0]
    e_psi = np.angle(np.exp(1j * (damped.log.psi[half] - damped.log.desired[:, 1])))
    assert math.sqrt(float(np.mean(e_l**2))) < 1e-3
    assert math.sqrt(float(np.mean(e_psi**2))) < 1e-2


def test_c_backend_equals_python_backend_on_the_damped_model(tmp_path, monkeypatch):
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    sc = _scenario("paper-damped", 2.0)
    funcs = load_model_functions("paper-damped")
    py = simulate(sc, "ra-smc", funcs, progress=False)
    c = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    for name in ("q", "dq", "l", "psi", "s", "u", "d", "d_hat"):
        assert np.array_equal(getattr(py.log, name), getattr(c.log, name)), name

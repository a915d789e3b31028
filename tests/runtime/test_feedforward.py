"""The nominal feed-forward of ``ra-smc-ff`` (docs/feedforward.md): ``d_0 = L u_i + F``.

:func:`runtime.control.sliding_mode.nominal_d_function` evaluates the generated ``uncertainty_d``
(eq. 8) at ``Delta = 0`` and ``pi = 0``. It is held to two independent computations:
the NumPy oracle :mod:`tests.oracles.feedforward` (the output's acceleration with
``u_k = 0``, by a central difference along eq. 3, no symbolic algebra) and the generated
``formation_terms`` (``L u_i + F`` from the matrices of eq. 7).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from runtime.base.errors import InputFileError
from runtime.base.paths import GENERATED_DIR
from runtime.control import sliding_mode as sm
from runtime.control.sliding_mode import ControllerConfig
from runtime.scenario.spec import SCENARIO_DIR, parse_scenario
from tests.oracles import feedforward as off

R = 0.05  # the paper's robot radius


@pytest.fixture(scope="module")
def nominal(paper_functions) -> ca.Function:
    return sm.nominal_d_function(paper_functions.uncertainty_d)


def _pair(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A leader and a follower state with the castor 2.2 r to 1.5 m from the leader."""
    q_i = rng.uniform([-1, -1, -math.pi], [1, 1, math.pi])
    dist, ang = rng.uniform(2.2 * R, 1.5), rng.uniform(-math.pi, math.pi)
    th_k = rng.uniform(-math.pi, math.pi)
    castor = q_i[:2] - dist * np.array([math.cos(ang), math.sin(ang)])
    q_k = np.array([*(castor - R * np.array([math.cos(th_k), math.sin(th_k)])), th_k])
    return np.r_[q_i, rng.normal(size=3)], np.r_[q_k, rng.normal(size=3)]


def test_nominal_d_is_the_acceleration_with_the_follower_idle(nominal):
    """d_0 equals ddx of eq. (7) at u_k = 0, Delta = 0, pi = 0 (the NumPy oracle)."""
    rng = np.random.default_rng(41)
    worst = 0.0
    for _ in range(30):
        leader, follower = _pair(rng)
        u_i = rng.normal(scale=2.0, size=2)
        got = np.asarray(nominal(leader[:3], leader[3:], follower[:3], follower[3:], u_i, R))
        want = off.nominal_d(leader, follower, u_i, R)
        err = float(np.abs(got.ravel() - want).max() / (1.0 + np.abs(want).max()))
        worst = max(worst, err)
        assert np.abs(want).max() > 1e-3
    assert worst < 1e-6  # the central difference's truncation and rounding (measured ~1e-7)


def test_nominal_d_is_L_u_i_plus_F_of_the_generated_terms(nominal):
    """d_0 = L u_i + F with L and F of the generated formation_terms (eq. 7), to rounding;
    d_0 is affine in u_i with slope L."""
    terms = ca.Function.load(str(GENERATED_DIR / "paper" / "casadi" / "formation_terms.casadi"))
    rng = np.random.default_rng(42)
    z3 = np.zeros(3)
    for _ in range(30):
        leader, follower = _pair(rng)
        u_i = rng.normal(size=2)
        args = (leader[:3], leader[3:], follower[:3], follower[3:])
        _G, L, F, _P = (np.asarray(v) for v in terms(*args, z3, z3, R))
        got = np.asarray(nominal(*args, u_i, R)).ravel()
        np.testing.assert_allclose(got, L @ u_i + F.ravel(), rtol=1e-12, atol=1e-12)
        at_zero = np.asarray(nominal(*args, np.zeros(2), R)).ravel()
        np.testing.assert_allclose(at_zero, F.ravel(), rtol=1e-12, atol=1e-12)


def test_ra_smc_ff_needs_the_nominal_function(paper_functions):
    f = paper_functions
    cfg = ControllerConfig(variant="ra-smc-ff")
    assert cfg.feedforward and cfg.compensated and not cfg.saturated
    with pytest.raises(ValueError, match="nominal_d"):
        sm.controller_step_function(f.relative_state, f.G_inv, 1e-3, cfg)
    # the other variants do not read u_i: any value gives the same step
    step = sm.controller_step_function(f.relative_state, f.G_inv, 1e-3, ControllerConfig())
    leader, follower = _pair(np.random.default_rng(43))
    args = (leader[:3], leader[3:], follower[:3], follower[3:], [0.2, 1.0], np.zeros((625, 2)), R)
    a, b = step(*args, [0.0, 0.0]), step(*args, [5.0, -7.0])
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(np.asarray(x), np.asarray(y))


def test_the_scenario_selects_ra_smc_ff():
    text = (SCENARIO_DIR / "line-circle.toml").read_text()  # it has no [controller] table
    sc = parse_scenario(text + '\n[controller]\nvariant = "ra-smc-ff"\n', "ff.toml")
    assert sc.controller.variant == "ra-smc-ff"
    with pytest.raises(InputFileError, match="controller.variant"):
        parse_scenario(text + '\n[controller]\nvariant = "ra-smc-fff"\n', "bad.toml")

"""The psi input of the fuzzy system (runtime.control.fuzzy.fis_psi, ``[fuzzy] psi_input``).

``psi`` of eq. (6) is wrapped to ``(-pi, pi]``; a follower with ``psi^d = pi`` sits on the
wrap. The continuous input (the default) moves psi by whole turns onto
``(psi^d - pi, psi^d + pi]``, so the FIS input and with it ``d_hat`` (eq. 13) do not jump
when psi crosses ``+-pi``; ``psi_input = "wrapped"`` keeps the wrapped psi.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from runtime.base.angles import wrap_angle
from runtime.base.errors import InputFileError
from runtime.control import fuzzy
from runtime.control import sliding_mode as sm
from runtime.scenario.spec import SCENARIO_DIR, load_scenario, parse_scenario
from runtime.sim.simulate import simulate

R = 0.05


def _fis_psi(mode: str) -> ca.Function:
    psi, psi_d = ca.SX.sym("psi"), ca.SX.sym("psi_d")
    cfg = fuzzy.FuzzyConfig(psi_input=mode)
    return ca.Function("fis_psi", [psi, psi_d], [fuzzy.fis_psi(psi, psi_d, cfg)])


def test_continuous_psi_is_psi_on_the_branch_around_psi_d():
    f = _fis_psi("continuous")
    rng = np.random.default_rng(7)
    for _ in range(2000):
        psi = float(wrap_angle(rng.uniform(-4, 4)))
        psi_d = rng.uniform(-4, 4)
        a = float(f(psi, psi_d))
        assert psi_d - math.pi - 1e-12 < a <= psi_d + math.pi + 1e-12
        assert a == pytest.approx(psi_d + float(wrap_angle(psi - psi_d)), abs=1e-12)
        assert math.remainder(a - psi, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        if abs(psi - psi_d) <= math.pi:
            assert a == psi  # bit for bit: the runs that never cross keep their numbers
    assert float(_fis_psi("wrapped")(3.0, -3.0)) == 3.0


def test_crossing_pi_moves_the_fis_input_and_d_hat_smoothly(paper_functions):
    """A follower swept across psi = pi (psi^d = pi, robots at rest, a random Theta): the
    wrapped input jumps by 2 pi and d_hat with it; the continuous input moves by the sweep's
    step and d_hat by as little."""
    f = paper_functions
    theta = np.random.default_rng(8).normal(size=(625, 2))
    leader = np.zeros(6)  # at the origin, heading 0: the castor sits at l [cos psi, sin psi]
    x_d, l_ = np.array([0.3, math.pi]), 0.3
    psis = math.pi + np.linspace(-0.02, 0.02, 81)
    out = {}
    for mode in fuzzy.PSI_INPUTS:
        fz = fuzzy.FuzzyConfig(psi_input=mode)
        step = sm.controller_step_function(
            f.relative_state, f.G_inv, 1e-3, sm.ControllerConfig(), fz
        )
        d_hat, psi_log = [], []
        for p in psis:
            th_k = 0.4
            castor = l_ * np.array([math.cos(p), math.sin(p)])
            q_k = np.r_[castor - R * np.array([math.cos(th_k), math.sin(th_k)]), th_k]
            res = step(leader[:3], leader[3:], q_k, np.zeros(3), x_d, theta, R, np.zeros(2))
            d_hat.append(np.asarray(res[2]).ravel())
            psi_log.append(float(res[4][1]))
        out[mode] = np.array(d_hat)
        psi_log = np.array(psi_log)
    assert np.abs(np.diff(psi_log)).max() > 6.0  # the wrapped psi of eq. (6) does jump
    jump_wrapped = np.abs(np.diff(out["wrapped"], axis=0)).max()
    jump_continuous = np.abs(np.diff(out["continuous"], axis=0)).max()
    assert jump_wrapped > 0.2
    assert jump_continuous < 0.02 * jump_wrapped


def test_the_scenario_key():
    text = (SCENARIO_DIR / "pentagon-line.toml").read_text()
    assert load_scenario("pentagon-line").fuzzy.psi_input == "continuous"
    sc = parse_scenario(text + '\n[fuzzy]\npsi_input = "wrapped"\n', "p.toml")
    assert sc.fuzzy.psi_input == "wrapped"
    with pytest.raises(InputFileError, match=r"p\.toml.*fuzzy\.psi_input"):
        parse_scenario(text + '\n[fuzzy]\npsi_input = "unwrapped"\n', "p.toml")
    with pytest.raises(ValueError, match="psi_input"):
        fuzzy.FuzzyConfig(psi_input="x")


def test_pentagon_follower_3_before_and_after(tmp_path, monkeypatch):
    """The 20 s of pentagon-line (§4.3) on the C backend: follower 3 (psi^d = pi) crosses
    the wrap hundreds of times in the second half. With the wrapped input each crossing
    is a 2 pi jump of the FIS input and a jump of d_hat_2 of order 1; with the continuous
    input neither (docs/feedforward.md has the numbers)."""
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    sc = load_scenario("pentagon-line")
    f = [x.id for x in sc.followers].index(3)
    psi_d = sc.followers[f].desired[1]
    stats = {}
    for mode in fuzzy.PSI_INPUTS:
        s2 = dataclasses.replace(sc, fuzzy=dataclasses.replace(sc.fuzzy, psi_input=mode))
        log = simulate(s2, "ra-smc", progress=False, backend="c").log
        half = slice(log.t.size // 2, None)
        psi = log.psi[half, f]
        a = psi if mode == "wrapped" else psi_d + wrap_angle(psi - psi_d)
        stats[mode] = (
            int((np.abs(np.diff(a)) > math.pi).sum()),
            float(np.abs(np.diff(log.d_hat[half, f, 1])).max()),
        )
    assert stats["wrapped"][0] > 500 and stats["wrapped"][1] > 1.0
    assert stats["continuous"][0] == 0 and stats["continuous"][1] < 0.05

"""The truncated compensator (``[fuzzy] truncate``, docs/truncation.md) and its bound.

The kept levels and the renormalised basis are checked against a NumPy oracle that keeps
the k nearest centres by distance; the bound of :mod:`runtime.control.truncation` on
``|d_hat - d_hat'|`` and on the adaptive step is checked on closed loops: a short
line-circle run with the truncated controller is replayed period by period through the
runtime's controller step (whose ``d_hat`` must be the run's, bit for bit, so its
``Theta_n`` is the run's), and at every period the full rule base's ``d_hat`` on that
``Theta_n`` (the oracle's 625-rule basis) stays within the bound computed from that
period's ``Theta_n`` and input.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from runtime.base.errors import InputFileError
from runtime.control import truncation
from runtime.control.fuzzy import FuzzyConfig, basis_parts_function
from runtime.control.sliding_mode import controller_step_function
from runtime.scenario.spec import SCENARIO_DIR, load_scenario, parse_scenario
from runtime.sim.simulate import simulate, with_overrides
from tests.oracles import fuzzy as oracle


def _truncated_oracle(a: np.ndarray, cfg: FuzzyConfig) -> np.ndarray:
    """``xi'``: per input the ``k`` nearest centres (ties to the lower level), their
    memberships renormalised, the others 0; ``kron`` over the inputs."""
    n = oracle.normalised_memberships(a, cfg)
    c = cfg.centre_array()
    xi = np.ones(1)
    for p in range(cfg.n_inputs):
        order = np.lexsort((np.arange(cfg.n_levels), np.abs(a[p] - c[p])))
        keep = np.zeros(cfg.n_levels)
        keep[order[: cfg.n_kept]] = n[p][order[: cfg.n_kept]]
        xi = np.kron(xi, keep / keep.sum())
    return xi


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_the_basis_keeps_the_nearest_levels_renormalised(k):
    cfg = FuzzyConfig(truncate=k)
    f = basis_parts_function(cfg)
    rng = np.random.default_rng(k)
    for a in rng.uniform(-2.5, 2.5, (100, 4)):
        head, last = (np.asarray(v).ravel() for v in f(a))
        xi = np.kron(head, last)
        np.testing.assert_allclose(xi, _truncated_oracle(a, cfg), rtol=0, atol=1e-14)
        assert np.count_nonzero(xi) == k**4 and abs(xi.sum() - 1.0) < 1e-13


def test_truncate_is_read_from_the_scenario_and_checked():
    text = (SCENARIO_DIR / "line-circle.toml").read_text()
    assert parse_scenario(text + "\n[fuzzy]\ntruncate = 3\n").fuzzy.n_active == 81
    assert parse_scenario(text).fuzzy.n_active == 625  # the paper's full rule base
    for bad, what in (("6", "at most the 5 levels"), ("0", ">= 1"), ("2.0", "an integer")):
        with pytest.raises(InputFileError, match=what) as info:
            parse_scenario(text + f"\n[fuzzy]\ntruncate = {bad}\n", "x.toml")
        assert "fuzzy.truncate" in str(info.value) and "x.toml" in str(info.value)


def test_the_worst_dropped_mass_of_the_paper_widths():
    """Centres pi/4 apart, width sqrt(2) pi / 8: mu_j = exp(-(t - j)^2) in spacings t; the
    supremum is at a midpoint for odd k and at a centre for even k (docs/truncation.md)."""
    e = np.exp
    mid = 2 * e(-0.25) + 2 * e(-2.25) + e(-6.25)  # the memberships' sum at t = 1.5
    centre = 1 + 2 * e(-1.0) + 2 * e(-4.0)  # at t = 2
    expected = {
        1: 1 - e(-0.25) / mid,
        2: (e(-1.0) + 2 * e(-4.0)) / centre,
        3: (e(-2.25) + e(-6.25)) / mid,
        4: e(-4.0) / centre,
    }
    for k, r in expected.items():
        got = truncation.worst_dropped_mass(FuzzyConfig(truncate=k), 2, step=2e-2)
        assert got == pytest.approx(r, rel=1e-9)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("k", [2, 3])
def test_the_bound_holds_per_period_on_a_closed_loop(paper_functions, k):
    base = load_scenario("line-circle")
    fz = dataclasses.replace(base.fuzzy, truncate=k)
    sc = dataclasses.replace(with_overrides(base, duration=0.2), fuzzy=fz)
    run = simulate(sc, "ra-smc", paper_functions, progress=False)
    assert run.completed
    log, cfg = run.log, sc.controller.with_variant("ra-smc")
    step = controller_step_function(
        paper_functions.relative_state, paper_functions.G_inv, sc.controller_period, cfg, fz
    )
    full = FuzzyConfig()
    prior = truncation.a_priori_factor(fz, step=2e-2)
    T, gamma = sc.controller_period, np.asarray(cfg.gamma)
    worst = 0.0
    for f in range(log.l.shape[1]):
        theta = np.zeros((fz.n_rules, 2))
        i, kf = int(log.leader_index[f]), f + 1
        for n in range(log.t.size):
            args = (log.q[n, i], log.dq[n, i], log.q[n, kf], log.dq[n, kf])
            _u, s, dh, nxt, _x = (
                np.asarray(v) for v in step(*args, log.desired[f], theta, sc.radius, 0)
            )
            np.testing.assert_array_equal(dh.ravel(), log.d_hat[n, f])  # the run's Theta_n
            rel = [float(v) for v in paper_functions.relative_state(*args, sc.radius)[:4]]
            psi_d = float(log.desired[f, 1])  # the FIS's psi input (runtime.control.fuzzy.fis_psi)
            psi_a = rel[1] - 2 * np.pi * np.ceil((rel[1] - psi_d - np.pi) / (2 * np.pi))
            a = np.array([rel[0], psi_a, rel[2], rel[3]])
            xi = oracle.basis(a, full)
            gap = np.abs(oracle.d_hat(theta, xi) - dh.ravel())
            bound = truncation.estimate_bound(fz, a, theta)
            assert np.all(gap <= bound * (1 + 1e-9) + 1e-12), (n, gap, bound)
            assert np.all(bound <= 2 * prior * np.max(np.abs(theta), axis=0) * (1 + 1e-9) + 1e-15)
            worst = max(worst, float(np.max(gap / np.maximum(bound, 1e-300))))
            # the adaptive step (eq. 21): full basis against the truncated one, same s
            deficit = 1.0 - truncation.kept_mass(fz, a)
            step_gap = np.abs(np.outer(xi, T * s.ravel() / gamma) - (nxt - theta))
            scale = T * np.abs(s.ravel()) / gamma
            assert np.all(step_gap <= deficit * scale * (1 + 1e-9) + 1e-15)
            assert np.all(step_gap.sum(axis=0) <= 2 * deficit * scale * (1 + 1e-9) + 1e-15)
            theta = nxt
    print(f"worst gap / bound: {worst:.3f}")
    assert worst > 0.05  # the bound is not vacuous: the gap reaches a share of it

"""Fuzzy compensator (eq. 11-13): the NumPy oracle's separable xi (tests/oracles/fuzzy.py)
against a direct 625-rule evaluation, and the product's CasADi factors of xi against it."""

from __future__ import annotations

import itertools
import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from runtime.base.errors import InputFileError
from runtime.control import fuzzy
from runtime.control.fuzzy import FuzzyConfig
from tests.oracles import fuzzy as ofz


def direct_xi(a, centres, widths):
    """Independent reference: loop over every rule, product inference, centre average."""
    m = len(centres)
    k = len(centres[0])
    w = []
    for levels in itertools.product(range(k), repeat=m):
        prod = 1.0
        for p, j in enumerate(levels):
            prod *= math.exp(-((a[p] - centres[p][j]) ** 2) / (2.0 * widths[p][j] ** 2))
        w.append(prod)
    total = sum(w)
    return np.array([x / total for x in w])


finite_inputs = arrays(
    np.float64, 4, elements=st.floats(-4.0, 4.0, allow_nan=False, allow_infinity=False)
)


def test_paper_defaults():
    cfg = FuzzyConfig()
    assert cfg.n_inputs == 4 and cfg.n_levels == 5 and cfg.n_rules == 625
    assert cfg.centres[1] == pytest.approx(
        [-math.pi / 2, -math.pi / 4, 0, math.pi / 4, math.pi / 2]
    )
    assert np.allclose(cfg.width_array(), math.sqrt(2) * math.pi / 8)


def test_matches_direct_rule_evaluation():
    cfg = FuzzyConfig()
    rng = np.random.default_rng(0)
    for a in rng.uniform(-2.5, 2.5, size=(5, 4)):
        np.testing.assert_allclose(
            ofz.basis(a, cfg), direct_xi(a, cfg.centres, cfg.widths), rtol=1e-12, atol=1e-15
        )


def test_matches_direct_with_per_input_config():
    centres = [[-1.0, 0.0, 1.0], [-2.0, 0.5, 3.0], [0.0, 0.1, 0.2], [-0.3, 0.0, 0.3]]
    widths = [[0.5, 0.6, 0.7], [1.0, 1.0, 1.0], [0.05, 0.1, 0.2], [0.3, 0.2, 0.1]]
    cfg = FuzzyConfig(centres=tuple(map(tuple, centres)), widths=tuple(map(tuple, widths)))
    assert cfg.n_rules == 81
    a = np.array([0.3, -1.0, 0.12, 0.05])
    np.testing.assert_allclose(ofz.basis(a, cfg), direct_xi(a, centres, widths), rtol=1e-12)


def test_rule_order_first_input_slowest():
    cfg = FuzzyConfig()
    levels = ofz.rule_levels(cfg)
    assert levels.shape == (625, 4)
    assert [tuple(r) for r in levels] == list(itertools.product(range(5), repeat=4))
    # the rule (PB, NB, ZO, NS) is index 4*125 + 0*25 + 2*5 + 1
    a = np.array([10.0, -10.0, 0.0, -math.pi / 4])  # sharply in PB, NB, ZO, NS
    xi = ofz.basis(a, cfg)
    assert int(np.argmax(xi)) == 4 * 125 + 0 * 25 + 2 * 5 + 1


@settings(max_examples=60, deadline=None)
@given(finite_inputs)
def test_xi_is_a_partition_of_unity(a):
    xi = ofz.basis(a)
    assert xi.shape == (625,)
    assert np.all(xi >= 0.0)
    assert xi.sum() == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=30, deadline=None)
@given(finite_inputs)
def test_property_matches_direct(a):
    cfg = FuzzyConfig()
    np.testing.assert_allclose(
        ofz.basis(a, cfg), direct_xi(a, cfg.centres, cfg.widths), rtol=1e-9, atol=1e-300
    )


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, (7, 4), elements=st.floats(-5, 5, allow_nan=False)))
def test_batch_equals_single(a):
    xb = ofz.basis_batch(a)
    assert xb.shape == (7, 625)
    for n in range(7):
        np.testing.assert_array_equal(xb[n], ofz.basis(a[n]))


@settings(max_examples=30, deadline=None)
@given(
    arrays(np.float64, 4, elements=st.floats(-1e6, 1e6, allow_nan=False)),
)
def test_far_inputs_stay_finite(a):
    xi = ofz.basis(a)
    assert np.all(np.isfinite(xi))
    assert xi.sum() == pytest.approx(1.0)


def test_symmetry_under_input_negation():
    # centres are symmetric, so negating every input mirrors every level index
    a = np.array([0.3, -0.7, 1.1, 0.05])
    xi = ofz.basis(a).reshape(5, 5, 5, 5)
    xm = ofz.basis(-a).reshape(5, 5, 5, 5)
    np.testing.assert_allclose(xm, xi[::-1, ::-1, ::-1, ::-1], rtol=1e-12)


def test_d_hat_single_and_batched():
    rng = np.random.default_rng(1)
    theta = rng.normal(size=(3, 625, 2))
    a = rng.uniform(-1, 1, size=(3, 4))
    xi = ofz.basis_batch(a)
    dh = ofz.d_hat(theta, xi)
    assert dh.shape == (3, 2)
    for n in range(3):
        np.testing.assert_allclose(dh[n], theta[n].T @ xi[n], rtol=1e-12)
        np.testing.assert_allclose(ofz.d_hat(theta[n], xi[n]), theta[n].T @ xi[n], rtol=1e-12)
    # constant Theta rows reproduce the constant (partition of unity)
    const = np.tile([0.7, -0.2], (625, 1))
    np.testing.assert_allclose(ofz.d_hat(const, xi[0]), [0.7, -0.2], rtol=1e-12)
    assert fuzzy.initial_theta().shape == (625, 2)
    assert fuzzy.initial_theta(n=4).shape == (4, 625, 2)


def _xi_sx(a: ca.SX, cfg: FuzzyConfig | None = None) -> ca.SX:
    """xi = kron(head, last) from the product's two factors (eq. 11)."""
    return ca.kron(*fuzzy.basis_parts_sx(a, cfg))


_A = ca.SX.sym("a", 4)
_BASIS_FN = ca.Function("xi", [_A], [_xi_sx(_A)])


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, 4, elements=st.floats(-50, 50, allow_nan=False)))
def test_casadi_builder_agrees_with_numpy(a):
    f = _BASIS_FN
    np.testing.assert_allclose(np.asarray(f(a)).ravel(), ofz.basis(a), rtol=1e-12, atol=1e-15)


def test_casadi_builder_shape_and_symbolic_use():
    a = ca.SX.sym("a", 4)
    xi = _xi_sx(a)
    assert xi.shape == (625, 1)
    theta = ca.DM(np.random.default_rng(2).normal(size=(625, 2)))
    f = ca.Function("dh", [a], [ca.mtimes(theta.T, xi)])
    x = np.array([0.2, 1.0, -0.1, 0.3])
    np.testing.assert_allclose(
        np.asarray(f(x)).ravel(), ofz.d_hat(np.asarray(theta), ofz.basis(x)), rtol=1e-12
    )
    with pytest.raises(ValueError):
        fuzzy.basis_parts_sx(ca.SX.sym("b", 3))


@pytest.mark.parametrize("levels", [5, 3])
def test_basis_parts_are_the_two_factors_of_xi(levels):
    """head (K^3) and last (K): xi = kron(head, last), each a partition of unity, and the
    controller's contraction sum_j last_j sum_k head_k Theta[kK + j] is Theta^T xi."""
    centres = np.linspace(-1.5, 1.5, levels).tolist()
    cfg = FuzzyConfig.from_mapping({"centres": centres, "widths": 0.6})
    parts = fuzzy.basis_parts_function(cfg)
    rng = np.random.default_rng(11)
    for a in rng.normal(scale=1.5, size=(20, 4)):
        head, last = (np.asarray(v).ravel() for v in parts(a))
        assert head.shape == (levels**3,) and last.shape == (levels,)
        assert head.sum() == pytest.approx(1.0, abs=1e-14)
        assert last.sum() == pytest.approx(1.0, abs=1e-14)
        xi = ofz.basis(a, cfg)
        np.testing.assert_allclose(np.kron(head, last), xi, rtol=1e-13, atol=1e-16)
        theta = rng.normal(size=(levels**4, 2))
        blocks = theta.reshape(levels**3, levels, 2)  # [k, j, q] = Theta[k K + j, q]
        contracted = np.einsum("j,kjq,k->q", last, blocks, head)
        np.testing.assert_allclose(contracted, ofz.d_hat(theta, xi), rtol=1e-12)


def test_config_validation_and_from_mapping():
    with pytest.raises(ValueError):
        FuzzyConfig(centres=((0.0, 1.0),), widths=((0.0, 1.0),))
    with pytest.raises(ValueError):
        FuzzyConfig(centres=((0.0, 1.0),), widths=((1.0,),))
    cfg = FuzzyConfig.from_mapping({"centres": [-1.0, 0.0, 1.0], "widths": 0.5})
    assert cfg.n_levels == 3 and cfg.n_rules == 81
    assert np.all(cfg.width_array() == 0.5)
    assert FuzzyConfig.from_mapping({}) == FuzzyConfig()
    with pytest.raises(InputFileError, match="fuzzy.center"):
        FuzzyConfig.from_mapping({"center": [1.0]}, source="x.toml")
    with pytest.raises(InputFileError, match="fuzzy.widths"):
        FuzzyConfig.from_mapping({"widths": "wide"})
    with pytest.raises(InputFileError, match="fuzzy"):
        FuzzyConfig.from_mapping({"widths": -1.0})


def test_equally_spaced_centres_are_detected_exactly():
    """The recurrence (runtime.control.fuzzy._spaced_exponentials) is used only for centres
    c_0 + j h with one width; any other input keeps its own exponentials (fsmc_init's same test)."""
    paper = FuzzyConfig()
    assert all(fuzzy.equal_spacing(paper, p) == math.pi / 4 for p in range(4))
    moved = [list(row) for row in paper.centres]
    moved[1][3] = moved[1][3] + 1e-9
    widths = [list(w) for w in paper.widths]
    widths[2][0] = widths[2][0] * 1.5
    cfg = FuzzyConfig(centres=tuple(map(tuple, moved)), widths=tuple(map(tuple, widths)))
    assert [fuzzy.equal_spacing(cfg, p) is None for p in range(4)] == [False, True, True, False]
    ratios = fuzzy.spacing_ratios(math.pi / 4, 2.0 * fuzzy.PAPER_WIDTH**2, 5)
    q = math.exp(-2.0 * (math.pi / 4) ** 2 / (2.0 * fuzzy.PAPER_WIDTH**2))
    np.testing.assert_allclose(ratios, [1.0, 1.0, q, q**2, q**3], rtol=1e-15)
    rng = np.random.default_rng(5)
    f = fuzzy.basis_parts_function(cfg)
    for a in rng.normal(scale=2.0, size=(50, 4)):
        head, last = (np.asarray(v).ravel() for v in f(a))
        np.testing.assert_allclose(np.kron(head, last), ofz.basis(a, cfg), rtol=1e-13, atol=1e-16)


def test_recurrence_differs_from_direct_exponentials_by_rounding_only():
    """Paper memberships (equally spaced): inputs from the centres to far outside (|a| ~ 40,
    where the outer levels underflow) give xi within 1e-15 of the direct exponentials of the
    NumPy oracle (measured: 3.3e-16); an input whose every (a - c_j)^2 overflows gives NaN, as
    the direct softmax does and fsmc_step refuses."""
    f = _BASIS_FN
    rng = np.random.default_rng(1)
    worst = 0.0
    for scale in (0.1, 1.0, 3.0, 10.0, 40.0):
        for a in rng.normal(scale=scale, size=(300, 4)):
            worst = max(worst, float(np.max(np.abs(np.asarray(f(a)).ravel() - ofz.basis(a)))))
    assert worst <= 1e-15
    edges = [x + s for x in fuzzy.PAPER_CENTRES for s in (0.0, math.pi / 8, 1e-12)]
    for x in edges:
        np.testing.assert_allclose(
            np.asarray(f([x, -x, 2 * x, 0.5])).ravel(),
            ofz.basis(np.array([x, -x, 2 * x, 0.5])),
            rtol=1e-13,
            atol=1e-16,
        )
    assert np.all(np.isnan(np.asarray(f([1e200, 0.0, 0.0, 0.0])).ravel()))

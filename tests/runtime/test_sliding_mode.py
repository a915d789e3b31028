"""Sliding mode law (eq. 16, 19, 20) and adaptive law (eq. 21): the NumPy oracle
(tests/oracles/controller.py) against hand computations and closed loops, and the
product's CasADi step against the oracle."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.base.angles import wrap_angle, wrap_angle_mx
from runtime.base.errors import InputFileError
from runtime.control import fuzzy
from runtime.control import sliding_mode as sm
from runtime.control.sliding_mode import ControllerConfig
from runtime.model.functions import load_model_functions
from tests.oracles import controller as oc
from tests.oracles import feedforward as off
from tests.oracles import fuzzy as ofz
from tests.oracles.plant import rk4, robot_rhs

# ----------------------------------------------------------------- stand-ins for generated/


def stub_functions():
    """Hand-built equivalents of the generated relative_state and G_inv (eq. 4-7)."""
    q_i, dq_i, q_k, dq_k = (ca.SX.sym(n, 3) for n in ("q_i", "dq_i", "q_k", "dq_k"))
    r = ca.SX.sym("r")
    xc = q_k[0] + r * ca.cos(q_k[2])
    yc = q_k[1] + r * ca.sin(q_k[2])
    l = ca.sqrt((q_i[0] - xc) ** 2 + (q_i[1] - yc) ** 2)
    psi_raw = ca.pi + ca.atan2(q_i[1] - yc, q_i[0] - xc) - q_i[2]
    psi = ca.atan2(ca.sin(psi_raw), ca.cos(psi_raw))
    z = ca.vertcat(q_i, q_k)
    dz = ca.vertcat(dq_i, dq_k)
    dl = ca.jtimes(l, z, dz)
    dpsi = ca.jtimes(psi_raw, z, dz)
    phi = psi + q_i[2] - q_k[2]
    args = [q_i, dq_i, q_k, dq_k, r]
    rel = ca.Function("relative_state", args, [l, psi, dl, dpsi, phi])
    G = ca.vertcat(
        ca.horzcat(ca.cos(phi), r * ca.sin(phi)),
        ca.horzcat(-ca.sin(phi) / l, r * ca.cos(phi) / l),
    )
    return rel, ca.Function("G_inv", args, [ca.inv(G)])


# ----------------------------------------------------------------- config


def test_defaults_are_the_papers():
    cfg = ControllerConfig()
    assert cfg.variant == "ra-smc"
    assert cfg.lam == (2.3, 2.0) and cfg.kappa == (5.0, 15.0) and cfg.eta == (0.5, 0.5)
    assert cfg.gamma == (5e-5, 5e-5)
    assert cfg.compensated and not cfg.saturated
    assert not cfg.with_variant("smc").compensated
    assert cfg.with_variant("ra-smc-sat").saturated


def test_config_validation():
    with pytest.raises(ValueError, match="variant"):
        ControllerConfig(variant="pid")
    with pytest.raises(ValueError, match="kappa"):
        ControllerConfig(kappa=(1.0, -1.0))
    with pytest.raises(ValueError, match="boundary"):
        ControllerConfig(boundary=0.0)


def test_from_mapping():
    cfg = ControllerConfig.from_mapping(
        {"variant": "ra-smc-sat", "lambda": [1.0, 2.0], "eta": 0.3, "boundary": 0.1}
    )
    assert cfg == ControllerConfig(
        "ra-smc-sat", (1.0, 2.0), (5.0, 15.0), (0.3, 0.3), (5e-5,) * 2, 0.1
    )
    with pytest.raises(InputFileError, match=r"controller\.lamda") as ei:
        ControllerConfig.from_mapping({"lamda": 1.0}, source="f.toml")
    assert "allowed" in ei.value.problem and ei.value.path == "f.toml"
    with pytest.raises(InputFileError, match=r"controller\.variant"):
        ControllerConfig.from_mapping({"variant": "fancy"})
    with pytest.raises(InputFileError, match=r"controller\.kappa"):
        ControllerConfig.from_mapping({"kappa": [1.0, 2.0, 3.0]})
    with pytest.raises(InputFileError, match=r"controller\.eta"):
        ControllerConfig.from_mapping({"eta": -1})
    with pytest.raises(InputFileError, match=r"controller\.gamma"):
        ControllerConfig.from_mapping({"gamma": True})


# ----------------------------------------------------------------- eq. 16, 19


@settings(max_examples=100, deadline=None)
@given(st.floats(-50, 50, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = float(wrap_angle(a))
    assert -math.pi < w <= math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-9)


def test_wrap_angle_boundaries():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(0.0) == 0.0


def test_formation_error_wraps_psi_only():
    # pentagon follower 3: psi^d = pi, measured psi just across the wrap
    x = np.array([0.5, -math.pi + 0.1])
    x_e, dx_e = oc.formation_error(x, [0.2, -0.3], [0.32, math.pi])
    np.testing.assert_allclose(x_e, [0.18, 0.1], atol=1e-12)
    np.testing.assert_array_equal(dx_e, [0.2, -0.3])
    # l is never wrapped
    x_e, _ = oc.formation_error([10.0, 0.0], [0, 0], [0.1, 0.0])
    assert x_e[0] == pytest.approx(9.9)
    # batched
    xb = np.array([[0.5, 3.0], [0.1, -3.0]])
    x_e, _ = oc.formation_error(xb, np.zeros((2, 2)), np.array([[0.4, -3.0], [0.2, 3.0]]))
    np.testing.assert_allclose(x_e, [[0.1, 6.0 - 2 * math.pi], [-0.1, 2 * math.pi - 6.0]])


def test_surface_and_reference_vector():
    cfg = ControllerConfig()
    x_e = np.array([0.1, -0.2])
    dx_e = np.array([0.3, 0.4])
    s = oc.sliding_surface(x_e, dx_e, cfg)
    np.testing.assert_allclose(s, [0.3 + 2.3 * 0.1, 0.4 - 2.0 * 0.2])
    delta = oc.reference_vector(x_e, cfg)
    # eq. 24: s = dx - delta (dx = dx_e for constant x_d)
    np.testing.assert_allclose(s, dx_e - delta)
    np.testing.assert_allclose(oc.reference_rate(dx_e, cfg), [-2.3 * 0.3, -2.0 * 0.4])


# ----------------------------------------------------------------- eq. 20


def _random_G(rng):
    phi = rng.uniform(-math.pi, math.pi)
    l = rng.uniform(0.1, 1.5)
    r = 0.05
    return np.array(
        [[math.cos(phi), r * math.sin(phi)], [-math.sin(phi) / l, r * math.cos(phi) / l]]
    )


@pytest.mark.parametrize("variant", sm.VARIANTS)
def test_closed_loop_surface_dynamics(variant):
    """ddx = G u + d with eq. 20 gives ds/dt = ddx - ddelta = d - d_hat - kappa s - eta sw(s)."""
    cfg = ControllerConfig(variant=variant)
    rng = np.random.default_rng(3)
    for _ in range(20):
        G = _random_G(rng)
        d = rng.normal(size=2)
        d_hat = rng.normal(size=2)
        s = rng.normal(scale=0.2, size=2)
        dx_e = rng.normal(size=2)
        u = oc.control_law(np.linalg.inv(G), d_hat, s, dx_e, cfg)
        ddx = G @ u + d
        ds = ddx - oc.reference_rate(dx_e, cfg)
        sw = np.clip(s / cfg.boundary, -1, 1) if cfg.saturated else np.sign(s)
        dh = d_hat if cfg.compensated else 0.0
        expected = d - dh - np.array(cfg.kappa) * s - np.array(cfg.eta) * sw
        np.testing.assert_allclose(ds, expected, rtol=1e-10, atol=1e-12)


def test_smc_equals_ra_smc_without_d_hat():
    rng = np.random.default_rng(4)
    G_inv = np.linalg.inv(_random_G(rng))
    s, dx_e, d_hat = rng.normal(size=(3, 2))
    ra = ControllerConfig()
    u_smc = oc.control_law(G_inv, d_hat, s, dx_e, ra.with_variant("smc"))
    np.testing.assert_allclose(u_smc, oc.control_law(G_inv, np.zeros(2), s, dx_e, ra))
    theta = rng.normal(size=(625, 2))
    np.testing.assert_array_equal(
        oc.adapt(theta, np.ones(625) / 625, s, 1e-3, ra.with_variant("smc")), theta
    )


def test_sat_equals_sign_outside_boundary_layer():
    rng = np.random.default_rng(5)
    G_inv = np.linalg.inv(_random_G(rng))
    ra = ControllerConfig(boundary=0.05)
    sat = ra.with_variant("ra-smc-sat")
    dx_e, d_hat = rng.normal(size=(2, 2))
    for s in ([0.06, -0.3], [-0.051, 2.0], [1.0, -1.0]):
        np.testing.assert_allclose(
            oc.control_law(G_inv, d_hat, s, dx_e, sat), oc.control_law(G_inv, d_hat, s, dx_e, ra)
        )
    # inside: linear
    np.testing.assert_allclose(oc.switching([0.025, -0.01], sat), [0.5, -0.2])
    np.testing.assert_array_equal(oc.switching([0.025, -0.01], ra), [1.0, -1.0])


def test_control_law_batched_equals_single():
    rng = np.random.default_rng(6)
    cfg = ControllerConfig()
    n = 4
    G_inv = np.stack([np.linalg.inv(_random_G(rng)) for _ in range(n)])
    d_hat, s, dx_e = rng.normal(size=(3, n, 2))
    ub = oc.control_law(G_inv, d_hat, s, dx_e, cfg)
    assert ub.shape == (n, 2)
    for k in range(n):
        np.testing.assert_allclose(ub[k], oc.control_law(G_inv[k], d_hat[k], s[k], dx_e[k], cfg))


# ----------------------------------------------------------------- eq. 21


def test_adapt_against_hand_computation():
    cfg = ControllerConfig(gamma=(5e-5, 1e-4))
    theta = np.zeros((625, 2))
    xi = np.zeros(625)
    xi[7] = 0.75
    xi[300] = 0.25
    s = np.array([0.02, -0.01])
    T = 1e-3
    nxt = oc.adapt(theta, xi, s, T, cfg)
    # column q += T * xi * s_q / Gamma_q: 1e-3 * 0.75 * 0.02 / 5e-5 = 0.3
    assert nxt[7, 0] == pytest.approx(0.3)
    assert nxt[300, 0] == pytest.approx(1e-3 * 0.25 * 0.02 / 5e-5)
    assert nxt[7, 1] == pytest.approx(1e-3 * 0.75 * -0.01 / 1e-4)  # -0.075
    assert np.count_nonzero(nxt) == 4
    assert np.all(theta == 0.0)  # pure: input untouched
    # the estimate moves toward the sign of s (d - d_hat > 0 drives s up, so d_hat rises)
    dh0 = ofz.d_hat(theta, xi)
    dh1 = ofz.d_hat(nxt, xi)
    assert dh1[0] > dh0[0] and dh1[1] < dh0[1]


def test_adapt_batched():
    rng = np.random.default_rng(7)
    cfg = ControllerConfig()
    theta = rng.normal(size=(3, 625, 2))
    xi = ofz.basis_batch(rng.normal(size=(3, 4)))
    s = rng.normal(size=(3, 2))
    nb = oc.adapt(theta, xi, s, 1e-3, cfg)
    for k in range(3):
        np.testing.assert_allclose(nb[k], oc.adapt(theta[k], xi[k], s[k], 1e-3, cfg))
        np.testing.assert_allclose(
            nb[k], theta[k] + 1e-3 * np.outer(xi[k], s[k]) @ np.diag(1 / np.array(cfg.gamma))
        )


def test_adaptation_drives_estimate_to_constant_disturbance():
    """Closed loop on ddx = G u + d with constant d: d_hat -> d, s -> 0 (Theorem 1)."""
    cfg = ControllerConfig(variant="ra-smc-sat")
    rng = np.random.default_rng(8)
    G = _random_G(rng)
    G_inv = np.linalg.inv(G)
    d = np.array([0.4, -0.8])
    x_d = np.array([0.3, 0.5])
    x = np.array([0.31, 0.49])
    dx = np.zeros(2)
    theta = fuzzy.initial_theta()
    T = 1e-3
    for _ in range(4000):
        out = oc.controller_step(x, dx, x_d, G_inv, theta, T, cfg)
        ddx = G @ out.u + d
        x = x + T * dx
        dx = dx + T * ddx
        theta = out.Theta_next
    np.testing.assert_allclose(out.d_hat, d, atol=0.02)
    assert np.all(np.abs(out.s) < 0.01)


# ----------------------------------------------------------------- composite and CasADi twin


def test_controller_step_single_and_batched():
    rng = np.random.default_rng(9)
    cfg = ControllerConfig()
    x = rng.uniform(0.1, 1.0, size=(3, 2))
    dx = rng.normal(size=(3, 2))
    x_d = np.array([[0.13, 1.5], [0.26, 1.5], [0.4, -1.5]])
    G_inv = np.stack([np.linalg.inv(_random_G(rng)) for _ in range(3)])
    theta = rng.normal(size=(3, 625, 2))
    ob = oc.controller_step(x, dx, x_d, G_inv, theta, 1e-3, cfg)
    for k in range(3):
        o = oc.controller_step(x[k], dx[k], x_d[k], G_inv[k], theta[k], 1e-3, cfg)
        for a, b in zip(o, ob, strict=True):
            np.testing.assert_allclose(a, b[k], rtol=1e-12)
    # smc: d_hat logged as zero, Theta frozen
    o = oc.controller_step(x[0], dx[0], x_d[0], G_inv[0], theta[0], 1e-3, cfg.with_variant("smc"))
    assert np.all(o.d_hat == 0) and np.all(o.Theta_next == theta[0])


def _nominal_d() -> ca.Function:
    return sm.nominal_d_function(load_model_functions("paper").uncertainty_d)


@pytest.mark.parametrize("variant", sm.VARIANTS)
def test_casadi_controller_step_agrees_with_numpy(variant):
    rel, G_inv = stub_functions()
    cfg = ControllerConfig(variant=variant)
    nominal = _nominal_d()
    f = sm.controller_step_function(rel, G_inv, 1e-3, cfg, nominal_d=nominal)
    rng = np.random.default_rng(10)
    r = 0.05
    for _ in range(3):
        q_i, q_k = rng.normal(size=(2, 3))
        dq_i, dq_k = rng.normal(size=(2, 3))
        u_i = rng.normal(size=2)
        x_d = np.array([0.3, math.pi])
        theta = rng.normal(size=(625, 2))
        l, psi, dl, dpsi, _phi = (float(v) for v in rel(q_i, dq_i, q_k, dq_k, r))
        gi = np.asarray(G_inv(q_i, dq_i, q_k, dq_k, r))
        d_0 = off.nominal_d(np.r_[q_i, dq_i], np.r_[q_k, dq_k], u_i, r)
        ref = oc.controller_step([l, psi], [dl, dpsi], x_d, gi, theta, 1e-3, cfg, d_0=d_0)
        tol = 1e-10 if not cfg.feedforward else 1e-6  # d_0 of the oracle: a difference
        out = f(q_i, dq_i, q_k, dq_k, x_d, theta, r, u_i)
        u, s, dh, tn, x = (np.asarray(v) for v in out)
        np.testing.assert_allclose(x.ravel(), [l, psi], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(u.ravel(), ref.u, rtol=tol, atol=1e-12)
        np.testing.assert_allclose(s.ravel(), ref.s, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(dh.ravel(), ref.d_hat, rtol=tol, atol=1e-12)
        np.testing.assert_allclose(tn, ref.Theta_next, rtol=1e-10, atol=1e-12)


def test_casadi_wrap_twin():
    a = ca.SX.sym("a")
    f = ca.Function("w", [a], [wrap_angle_mx(a)])
    for v in (-7.0, -math.pi, -1.0, 0.0, math.pi, 3.5, 12.0):
        assert float(f(v)) == pytest.approx(float(wrap_angle(v)), abs=1e-12)


@pytest.mark.parametrize(
    "variant",  # R-A SMC by default, the other variants in make bench
    [v if v == "ra-smc" else pytest.param(v, marks=pytest.mark.slow) for v in sm.VARIANTS],
)
def test_closed_loop_formation_with_paper_G(variant):
    """§4.1 follower 2 behind an ideal circling leader, with Delta and pi (eq. 30, 31).

    The product's controller step on the hand-built stand-ins of the generated
    relative state and G_inv; the follower plant is eq. 3 (tests/oracles/plant.py).
    The formation error must settle.
    """
    rel, G_inv = stub_functions()
    cfg = ControllerConfig(variant=variant)
    r, dt, T_end = 0.05, 1e-3, 4.0
    step = sm.controller_step_function(rel, G_inv, dt, cfg, nominal_d=_nominal_d())
    x_d = np.array([0.13, math.pi / 2])
    state = np.array([0.8, -0.4, 0.0, 0.0, 0.0, 0.0])
    eps = np.array([0.1, -0.12])
    theta = fuzzy.initial_theta()
    errs = []
    for n in range(int(T_end / dt)):
        t = n * dt
        q_i = np.array([0.5 * math.cos(t), 0.5 * math.sin(t), t + math.pi / 2])
        dq_i = np.array([-0.5 * math.sin(t), 0.5 * math.cos(t), 1.0])
        q_k, dq_k = state[:3], state[3:]
        # the ideal leader's input: v = 0.5 and w = 1 constant, so alpha = beta = 0
        u, _s, _dh, theta, x = step(q_i, dq_i, q_k, dq_k, x_d, theta, r, np.zeros(2))
        u, x = u.full().ravel(), x.full().ravel()
        errs.append([x[0] - x_d[0], wrap_angle(x[1] - x_d[1])])
        pi = np.full(3, 0.2 * math.sin(math.pi * t))
        state = rk4(lambda z, u=u, pi=pi: robot_rhs(z, u, eps, pi), state, dt)
    errs = np.array(errs)
    assert np.max(np.abs(errs[0])) > 1.0  # starts far from the formation
    assert np.max(np.abs(errs[-1000:, 0])) < 5e-3
    assert np.max(np.abs(errs[-1000:, 1])) < 5e-2

"""Leader tracker: reference unicycle, Kanayama error, closed loop on a perfect plant.

The NumPy oracle (tests/oracles/leader.py) against closed forms and in closed loop, and
the product's CasADi law and reference step against the oracle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.control.leader import (
    LeaderConfig,
    Reference,
    Signal,
    leader_control_function,
    reference_step_function,
)
from tests.oracles import leader
from tests.oracles.plant import rk4, robot_rhs


def closed_loop(ref, pose0, duration, dt=2e-3, cfg=None, dq0=(0.0, 0.0, 0.0)):
    """Leader at rest at pose0 tracking ref; zero-order-hold control at dt."""
    cfg = cfg or LeaderConfig()
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    poses = leader.reference_trajectory(t, ref)
    state = np.concatenate([pose0, dq0]).astype(float)
    errs = np.empty((t.size, 3))
    us = np.empty((t.size, 2))
    for n, tn in enumerate(t):
        rs = leader.reference_state(tn, poses[n], ref)
        errs[n] = leader.leader_tracking_error(state[:3], poses[n])
        us[n] = leader.leader_control(tn, state[:3], state[3:], rs, cfg)
        state = rk4(lambda x, u=us[n]: robot_rhs(x, u), state, dt)
    return t, errs, us, state


def test_signal():
    c = Signal.constant(0.5)
    assert c.is_constant and c.value(3.0) == 0.5 and c.rate(3.0) == 0.0
    s = Signal(amplitude=2.0, omega=3.0, phase=0.1, offset=0.5)
    assert not s.is_constant
    assert s.value(1.0) == pytest.approx(0.5 + 2 * math.sin(3.1))
    assert s.rate(1.0) == pytest.approx(6 * math.cos(3.1))
    with pytest.raises(ValueError):
        Signal(amplitude=math.nan)


def test_reference_closed_form_circle_of_section_4_1():
    ref = Reference((0.5, 0.0, math.pi / 2), Signal.constant(0.5), Signal.constant(1.0))
    t = np.linspace(0, 2 * math.pi, 50)
    p = leader.reference_trajectory(t, ref)
    # circle of radius v/w = 0.5 about the origin, counter-clockwise
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 0.5, atol=1e-12)
    np.testing.assert_allclose(p[:, 2], math.pi / 2 + t, atol=1e-12)
    np.testing.assert_allclose(p[-1], [0.5, 0.0, math.pi / 2 + 2 * math.pi], atol=1e-12)
    # straight line when w = 0 (the sinc form has no 0/0)
    line = Reference((0.0, 0.0, 0.0), Signal.constant(0.5), Signal.constant(0.0))
    np.testing.assert_allclose(leader.reference_trajectory(np.array([2.0]), line), [[1, 0, 0]])


def test_reference_rk4_matches_closed_form():
    pose0 = (0.2, -0.1, 0.3)
    exact = Reference(pose0, Signal.constant(0.7), Signal.constant(0.8))
    # force the RK4 path with a negligible sinusoid
    rk = Reference(pose0, Signal.constant(0.7), Signal(offset=0.8, amplitude=1e-300, omega=1.0))
    assert not rk.w.is_constant
    t = np.array([0.0, 0.5, 1.7, 3.0])
    np.testing.assert_allclose(
        leader.reference_trajectory(t, rk), leader.reference_trajectory(t, exact), atol=1e-10
    )


def test_reference_sine_heading_is_exact():
    # w = sin t: theta_r = theta0 + 1 - cos t exactly; RK4 is 4th order in theta
    ref = Reference((0.0, 0.0, 0.0), Signal.constant(1.0), Signal(amplitude=1.0, omega=1.0))
    t = np.linspace(0.0, 10.0, 11)
    p = leader.reference_trajectory(t, ref)
    np.testing.assert_allclose(p[:, 2], 1.0 - np.cos(t), atol=1e-12)
    # speed along the path is v = 1
    fine = leader.reference_trajectory(np.linspace(0, 1, 1001), ref)
    speed = np.hypot(*np.diff(fine[:, :2], axis=0).T) / 1e-3
    np.testing.assert_allclose(speed, 1.0, atol=1e-6)


def test_kanayama_error():
    q = np.array([1.0, 2.0, math.pi / 2])
    e = leader.leader_tracking_error(q, [1.0, 3.0, math.pi / 2 + 0.2])
    # reference 1 m straight ahead (the robot faces +y)
    np.testing.assert_allclose(e, [1.0, 0.0, 0.2], atol=1e-12)
    e = leader.leader_tracking_error(q, [0.0, 2.0, -math.pi])
    np.testing.assert_allclose(e, [0.0, 1.0, math.pi / 2], atol=1e-12)  # left of the robot
    v, w = leader.body_velocity(q, [0.0, 0.7, 0.3])
    assert v == pytest.approx(0.7) and w == 0.3


def test_zero_error_gives_feedforward_only():
    ref = Reference((0.0, 0.0, 0.0), Signal.constant(1.0), Signal(amplitude=1.0, omega=1.0))
    t = 0.4
    pose = leader.reference_trajectory(np.array([t]), ref)[0]
    rs = leader.reference_state(t, pose, ref)
    th = pose[2]
    dq = np.array([rs.v * math.cos(th), rs.v * math.sin(th), rs.w])
    u = leader.leader_control(t, pose, dq, rs, LeaderConfig())
    np.testing.assert_allclose(u, [0.0, math.cos(t)], atol=1e-12)


def test_closed_loop_converges_to_the_circle_of_section_4_1():
    """§4.1: leader at rest at [0.5, 0, pi/2], reference v = 0.5, w = 1."""
    pose0 = np.array([0.5, 0.0, math.pi / 2])
    ref = Reference(tuple(pose0), Signal.constant(0.5), Signal.constant(1.0))
    t, errs, us, state = closed_loop(ref, pose0, duration=10.0)
    assert np.max(np.abs(errs[t > 6.0])) < 2e-3
    # on the circle of radius 0.5 about the origin, at the reference speed
    assert math.hypot(state[0], state[1]) == pytest.approx(0.5, abs=2e-3)
    assert math.hypot(state[3], state[4]) == pytest.approx(0.5, abs=2e-3)
    assert state[5] == pytest.approx(1.0, abs=1e-2)
    assert np.all(np.isfinite(us))


def test_closed_loop_from_an_offset_pose_sine_reference():
    """§4.2 line-sine reference, leader started 0.3 m off and turned by 0.5 rad."""
    ref = Reference((0.0, 0.0, 0.0), Signal.constant(1.0), Signal(amplitude=1.0, omega=1.0))
    pose0 = np.array([-0.2, 0.3, -0.5])
    t, errs, _, _ = closed_loop(ref, pose0, duration=10.0)
    assert np.max(np.abs(errs[0])) > 0.2
    assert np.max(np.abs(errs[t > 7.0])) < 5e-3


def test_closed_loop_straight_line_without_feedforward():
    ref = Reference((0.0, 0.0, 0.0), Signal.constant(0.5), Signal.constant(0.0))
    cfg = LeaderConfig(feedforward=False, phi=0.0)  # sign instead of sat
    t, errs, _, _ = closed_loop(ref, np.array([0.0, 0.1, 0.2]), duration=10.0, cfg=cfg)
    assert np.max(np.abs(errs[t > 7.0])) < 1e-2


def test_config_validation():
    with pytest.raises(ValueError):
        LeaderConfig(k0=0.0)
    with pytest.raises(ValueError):
        LeaderConfig(p=(-1.0, 0.0))
    with pytest.raises(ValueError):
        leader.reference_trajectory(np.array([1.0, 0.5]), Reference((0, 0, 0), Signal(), Signal()))


@pytest.mark.parametrize(
    "ref",
    [
        Reference((0.5, 0.0, math.pi / 2), Signal.constant(0.5), Signal.constant(1.0)),
        Reference((0.0, 0.0, 0.0), Signal.constant(1.0), Signal(amplitude=1.0, omega=1.0)),
        Reference((0.1, -0.2, 0.3), Signal(0.6, 0.2, 2.0, 0.4), Signal(0.1, 0.5, 1.3, -0.2)),
    ],
    ids=["circle", "sine", "both-varying"],
)
@pytest.mark.parametrize("phi", [0.02, 0.0], ids=["sat", "sign"])
def test_casadi_law_and_reference_step_agree_with_the_oracle(ref, phi):
    """The product's leader_control_function and reference_step_function (what the
    simulator runs) against the oracle, at random states and times, to 1e-12."""
    cfg = LeaderConfig(phi=phi)
    law = leader_control_function(ref, cfg)
    T = 1e-3
    step = reference_step_function(ref, T)
    rng = np.random.default_rng(12)
    worst_u = 0.0
    for _ in range(50):
        t = float(rng.uniform(0.0, 20.0))
        pose = np.array(ref.pose0) + rng.normal(scale=[0.5, 0.5, 2.0])
        q = pose + rng.normal(scale=[0.3, 0.3, 0.5])
        dq = rng.normal(scale=0.5, size=3)
        want = leader.leader_control(t, q, dq, leader.reference_state(t, pose, ref), cfg)
        got = np.asarray(law(t, q, dq, pose)).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        worst_u = max(worst_u, float(np.abs(want).max()))
        np.testing.assert_allclose(
            np.asarray(step(t, pose)).ravel(),
            leader.reference_step(pose, t, T, ref),
            rtol=1e-12,
            atol=1e-14,
        )
    assert worst_u > 1.0  # the law really acted

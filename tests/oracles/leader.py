"""NumPy oracle of the leader's reference unicycle and tracker (the law of
runtime/control/leader.py).

The design is documented in :mod:`runtime.control.leader` (Kanayama error, kinematic
sliding mode outer loop, inner loop on the accelerations of eq. 3); this is the
same law written again over floats, to check the product's CasADi
:func:`runtime.control.leader.leader_control_function` and
:func:`runtime.control.leader.reference_step_function`.

Glossary: ``ReferenceState`` the reference at one instant (pose ``[x_r, y_r,
theta_r]``, ``v_r``, ``w_r`` and their rates); ``e = [e_x, e_y, e_theta]`` the
tracking error in the robot frame.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from runtime.base.angles import wrap_angle
from runtime.control.leader import LeaderConfig, Reference


class ReferenceState(NamedTuple):
    """The reference at one instant: pose ``[x_r, y_r, theta_r]``, velocities, accelerations."""

    pose: np.ndarray
    v: float
    w: float
    dv: float
    dw: float


def _unicycle(pose: np.ndarray, v: float, w: float) -> np.ndarray:
    return np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w])


def reference_step(pose: np.ndarray, t: float, dt: float, ref: Reference) -> np.ndarray:
    """One RK4 step of eq. 1 for the reference unicycle, from ``t`` to ``t + dt``."""
    pose = np.asarray(pose, dtype=float)
    h = 0.5 * dt
    vs = (ref.v.value(t), ref.v.value(t + h), ref.v.value(t + dt))
    ws = (ref.w.value(t), ref.w.value(t + h), ref.w.value(t + dt))
    k1 = _unicycle(pose, vs[0], ws[0])
    k2 = _unicycle(pose + h * k1, vs[1], ws[1])
    k3 = _unicycle(pose + h * k2, vs[1], ws[1])
    k4 = _unicycle(pose + dt * k3, vs[2], ws[2])
    return pose + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def reference_trajectory(t: np.ndarray, ref: Reference, max_step: float = 1e-3) -> np.ndarray:
    """Reference poses ``(T, 3)`` at the increasing times ``t`` (``t[0] >= 0``).

    Exact (closed form) for constant ``v`` and ``w``; otherwise RK4 with steps of
    at most ``max_step`` (theta is not wrapped, so it is continuous).
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or np.any(np.diff(t) < 0) or (t.size and t[0] < 0):
        raise ValueError("t must be a non-decreasing 1-D array of times >= 0")
    x0, y0, th0 = ref.pose0
    if ref.v.is_constant and ref.w.is_constant:
        v = float(ref.v.value(0.0))
        w = float(ref.w.value(0.0))
        half = 0.5 * w * t
        sinc = np.sinc(half / math.pi)  # sin(h)/h, exact at w = 0
        mid = th0 + half
        return np.stack(
            [x0 + v * t * np.cos(mid) * sinc, y0 + v * t * np.sin(mid) * sinc, th0 + w * t],
            axis=-1,
        )
    out = np.empty((t.size, 3))
    pose = np.array(ref.pose0, dtype=float)
    now = 0.0
    for n, target in enumerate(t):
        span = float(target) - now
        steps = math.ceil(span / max_step - 1e-9) if span > 0 else 0
        for j in range(steps):
            pose = reference_step(pose, now + j * span / steps, span / steps, ref)
        now = float(target)
        out[n] = pose
    return out


def reference_state(t: float, pose: np.ndarray, ref: Reference) -> ReferenceState:
    """Bundle the reference pose at ``t`` with ``v_r``, ``w_r`` and their rates."""
    return ReferenceState(
        np.asarray(pose, dtype=float),
        float(ref.v.value(t)),
        float(ref.w.value(t)),
        float(ref.v.rate(t)),
        float(ref.w.rate(t)),
    )


def leader_tracking_error(q: np.ndarray, ref_pose: np.ndarray) -> np.ndarray:
    """Kanayama error ``[e_x, e_y, e_theta]`` in the robot frame."""
    x, y, th = (float(v) for v in q)
    dx = float(ref_pose[0]) - x
    dy = float(ref_pose[1]) - y
    c, s = math.cos(th), math.sin(th)
    return np.array([c * dx + s * dy, -s * dx + c * dy, float(wrap_angle(float(ref_pose[2]) - th))])


def body_velocity(q: np.ndarray, dq: np.ndarray) -> tuple[float, float]:
    """Forward speed ``v = xdot cos theta + ydot sin theta`` and yaw rate ``w = thetadot``."""
    th = float(q[2])
    return float(dq[0]) * math.cos(th) + float(dq[1]) * math.sin(th), float(dq[2])


def _sw(z: float, phi: float) -> float:
    if phi == 0.0:
        return float(np.sign(z))
    return min(1.0, max(-1.0, z / phi))


def velocity_commands(
    q: np.ndarray, dq: np.ndarray, ref_state: ReferenceState, cfg: LeaderConfig
) -> tuple[float, float, np.ndarray]:
    """Outer kinematic sliding mode loop: ``(v_c, w_c, e)`` (runtime/control/leader.py docstring),
    the commands bounded by ``v_max``, ``w_max``."""
    e_x, e_y, e_th = e = leader_tracking_error(q, ref_state.pose)
    _, w = body_velocity(q, dq)
    v_r, w_r = ref_state.v, ref_state.w
    g = cfg.k0 * v_r * e_y
    sigma1 = e_x
    sigma2 = e_th + math.atan(g)
    a_y = cfg.k0 * v_r / (1.0 + g * g)
    a_v = cfg.k0 * e_y / (1.0 + g * g)
    v_c = v_r * math.cos(e_th) + w * e_y + cfg.q[0] * sigma1 + cfg.p[0] * _sw(sigma1, cfg.phi)
    num = (
        w_r
        + a_y * v_r * math.sin(e_th)
        + a_v * ref_state.dv
        + cfg.q[1] * sigma2
        + cfg.p[1] * _sw(sigma2, cfg.phi)
    )
    w_c = num / max(1.0 + a_y * e_x, cfg.den_min)
    v_c = min(cfg.v_max, max(-cfg.v_max, v_c))
    w_c = min(cfg.w_max, max(-cfg.w_max, w_c))
    return v_c, w_c, e


def leader_control(
    t: float, q: np.ndarray, dq: np.ndarray, ref_state: ReferenceState, cfg: LeaderConfig
) -> np.ndarray:
    """Leader input ``u = [alpha, beta]`` for eq. 3 (inner loop on the velocity commands).

    ``t`` is kept for the calling convention of the product's
    ``leader_control(t, q, dq, ref_pose)``; the law is time-invariant given ``ref_state``.
    """
    del t
    v_c, w_c, _ = velocity_commands(q, dq, ref_state, cfg)
    v, w = body_velocity(q, dq)
    ff = 1.0 if cfg.feedforward else 0.0
    return np.array(
        [ff * ref_state.dv + cfg.k_v * (v_c - v), ff * ref_state.dw + cfg.k_w * (w_c - w)]
    )

"""The leader's trajectory tracker: reference unicycle + kinematic sliding mode + inner loop.

The paper (§4) says only that "the leader is controlled by the kinematic based
sliding mode controller to track its predefined trajectories [30]" and gives
the reference velocities ``v_1^d``, ``w_1^d(t)``. This module fills that gap
with a documented design; nothing here is taken from the paper beyond eq. 1-3.

Glossary:

- ``Signal``         a velocity reference ``offset + amplitude sin(omega t + phase)``
  (a constant is ``amplitude = 0``), as data, never an expression string.
- ``Reference``      reference unicycle: initial pose (= the leader's initial pose,
  §4) and ``v_r(t)``, ``w_r(t)``. Its pose ``q_r = [x_r, y_r, theta_r]`` obeys eq. 1.
- ``ReferenceState`` the reference at one instant: pose, ``v_r``, ``w_r`` and their
  time derivatives.
- ``e = [e_x, e_y, e_theta]``  tracking error in the leader's body frame (Kanayama):
  ``[e_x, e_y] = R(theta)^T [x_r - x, y_r - y]``, ``e_theta = wrap(theta_r - theta)``.
  With the robot moving by eq. 1 at ``(v, w)``:
  ``de_x = w e_y - v + v_r cos e_theta``, ``de_y = -w e_x + v_r sin e_theta``,
  ``de_theta = w_r - w``.

Kinematic sliding mode law (outer loop, velocity commands ``v_c``, ``w_c``):

- surfaces ``sigma_1 = e_x`` and ``sigma_2 = e_theta + atan(k0 v_r e_y)``. On
  ``sigma = 0``: ``e_x = 0`` and ``de_y = -v_r sin(atan(k0 v_r e_y))``, so
  ``e_y -> 0`` whenever ``v_r != 0``, and then ``e_theta -> 0``.
- reaching law ``dsigma_j = -q_j sigma_j - p_j sw(sigma_j)`` with
  ``sw(z) = sat(z / phi)`` (boundary layer ``phi``; ``phi = 0`` gives ``sign``).
  Solving the error dynamics for the velocities gives

  ``v_c = v_r cos e_theta + w e_y + q_1 sigma_1 + p_1 sw(sigma_1)``

  ``w_c = (w_r + a_y v_r sin e_theta + a_v dv_r + q_2 sigma_2 + p_2 sw(sigma_2))
  / max(1 + a_y e_x, den_min)``

  with ``a_y = k0 v_r / (1 + (k0 v_r e_y)^2)`` and ``a_v = k0 e_y / (1 + (k0 v_r e_y)^2)``
  (partial derivatives of ``atan(k0 v_r e_y)``), ``w`` the measured yaw rate. The
  denominator is bounded below by ``den_min`` (an explicit guard: it vanishes
  only far from the reference, ``e_x ~ -1/(k0 v_r)``).

Inner loop (the plant of eq. 3 takes accelerations ``u = [alpha, beta]``):
``alpha = ff * dv_r + k_v (v_c - v)``, ``beta = ff * dw_r + k_w (w_c - w)`` with the
measured ``v = xdot cos theta + ydot sin theta`` and ``w = thetadot``. The
feedforward (``ff = 1`` if ``LeaderConfig.feedforward``) is the reference's
acceleration, which equals ``dv_c/dt``, ``dw_c/dt`` once the errors vanish.

Default gains (``LeaderConfig``): ``k0 = 4 s/m^2``, ``q = (2, 4) 1/s``,
``p = (0.05 m/s, 0.1 rad/s)``, ``phi = 0.02``, ``k_v = k_w = 20 1/s``
(inner loop 5x faster than the fastest outer pole), ``den_min = 0.5``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, overload

import casadi as ca
import numpy as np

from runtime.base.angles import wrap_angle, wrap_angle_mx


@dataclass(frozen=True)
class Signal:
    """``offset + amplitude * sin(omega * t + phase)``; a constant has ``amplitude = 0``."""

    offset: float = 0.0
    amplitude: float = 0.0
    omega: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        for name in ("offset", "amplitude", "omega", "phase"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite")

    @classmethod
    def constant(cls, value: float) -> Signal:
        """A constant signal."""
        return cls(offset=float(value))

    @property
    def is_constant(self) -> bool:
        """True when the value never changes."""
        return self.amplitude == 0.0 or self.omega == 0.0

    @overload
    def value(self, t: float) -> float: ...
    @overload
    def value(self, t: np.ndarray) -> np.ndarray: ...
    def value(self, t: float | np.ndarray) -> float | np.ndarray:
        """The signal at ``t``."""
        return self.offset + self.amplitude * np.sin(self.omega * np.asarray(t) + self.phase)

    def rate(self, t: float | np.ndarray) -> float | np.ndarray:
        """Its time derivative at ``t``."""
        return self.amplitude * self.omega * np.cos(self.omega * np.asarray(t) + self.phase)


@dataclass(frozen=True)
class Reference:
    """Reference unicycle (eq. 1) starting at ``pose0`` at ``t = 0`` with ``v(t)``, ``w(t)``."""

    pose0: tuple[float, float, float]
    v: Signal
    w: Signal


class ReferenceState(NamedTuple):
    """The reference at one instant: pose ``[x_r, y_r, theta_r]``, velocities, accelerations."""

    pose: np.ndarray
    v: float
    w: float
    dv: float
    dw: float


@dataclass(frozen=True)
class LeaderConfig:
    """Gains of the leader's tracker (module docstring for the law and units)."""

    k0: float = 4.0
    q: tuple[float, float] = (2.0, 4.0)
    p: tuple[float, float] = (0.05, 0.1)
    phi: float = 0.02
    k_v: float = 20.0
    k_w: float = 20.0
    feedforward: bool = True
    den_min: float = 0.5

    def __post_init__(self) -> None:
        if len(self.q) != 2 or len(self.p) != 2:
            raise ValueError("q and p need two entries each")
        vals = {"k0": self.k0, "k_v": self.k_v, "k_w": self.k_w, "den_min": self.den_min}
        vals |= {"q[0]": self.q[0], "q[1]": self.q[1]}
        for name, v in vals.items():
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if min(self.p) < 0 or not (math.isfinite(self.phi) and self.phi >= 0):
            raise ValueError("p must be >= 0 and phi a finite number >= 0")


# --------------------------------------------------------------------------- reference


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


# --------------------------------------------------------------------------- law


def tracking_error(q: np.ndarray, ref_pose: np.ndarray) -> np.ndarray:
    """Kanayama error ``[e_x, e_y, e_theta]`` in the robot frame (module docstring)."""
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
    """Outer kinematic sliding mode loop: ``(v_c, w_c, e)`` (module docstring)."""
    e_x, e_y, e_th = e = tracking_error(q, ref_state.pose)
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
    return v_c, w_c, e


def leader_control(
    t: float, q: np.ndarray, dq: np.ndarray, ref_state: ReferenceState, cfg: LeaderConfig
) -> np.ndarray:
    """Leader input ``u = [alpha, beta]`` for eq. 3 (module docstring).

    ``t`` is the current time; the law itself is time-invariant given
    ``ref_state`` (build it with :func:`reference_state`), ``t`` is kept so that
    every controller has the same calling convention.
    """
    del t
    v_c, w_c, _ = velocity_commands(q, dq, ref_state, cfg)
    v, w = body_velocity(q, dq)
    ff = 1.0 if cfg.feedforward else 0.0
    return np.array(
        [ff * ref_state.dv + cfg.k_v * (v_c - v), ff * ref_state.dw + cfg.k_w * (w_c - w)]
    )


# --------------------------------------------------------------------------- CasADi


def _signal_sx(sig: Signal, t: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``(value, rate)`` of a :class:`Signal` at the symbolic time ``t``."""
    arg = sig.omega * t + sig.phase
    return sig.offset + sig.amplitude * ca.sin(arg), sig.amplitude * sig.omega * ca.cos(arg)


def _sw_sx(z: ca.SX, phi: float) -> ca.SX:
    if phi == 0.0:
        return ca.sign(z)
    return ca.fmin(1.0, ca.fmax(-1.0, z / phi))


def leader_control_function(ref: Reference, cfg: LeaderConfig) -> ca.Function:
    """CasADi twin of :func:`leader_control` with the reference signals built in.

    ``leader_control(t, q[3], dq[3], ref_pose[3]) -> u[2]``: the same law and gains
    (module docstring); the NumPy version stays the readable reference and the
    tests hold the two to 1e-12.
    """
    t = ca.SX.sym("t")
    q, dq, pose = ca.SX.sym("q", 3), ca.SX.sym("dq", 3), ca.SX.sym("ref_pose", 3)
    v_r, dv_r = _signal_sx(ref.v, t)
    w_r, dw_r = _signal_sx(ref.w, t)
    c, s = ca.cos(q[2]), ca.sin(q[2])
    ddx, ddy = pose[0] - q[0], pose[1] - q[1]
    e_x, e_y = c * ddx + s * ddy, -s * ddx + c * ddy
    e_th = wrap_angle_mx(pose[2] - q[2])
    v = dq[0] * c + dq[1] * s
    w = dq[2]
    g = cfg.k0 * v_r * e_y
    sigma1 = e_x
    sigma2 = e_th + ca.atan(g)
    a_y = cfg.k0 * v_r / (1.0 + g * g)
    a_v = cfg.k0 * e_y / (1.0 + g * g)
    v_c = v_r * ca.cos(e_th) + w * e_y + cfg.q[0] * sigma1 + cfg.p[0] * _sw_sx(sigma1, cfg.phi)
    num = w_r + a_y * v_r * ca.sin(e_th) + a_v * dv_r + cfg.q[1] * sigma2
    num += cfg.p[1] * _sw_sx(sigma2, cfg.phi)
    w_c = num / ca.fmax(1.0 + a_y * e_x, cfg.den_min)
    ff = 1.0 if cfg.feedforward else 0.0
    u = ca.vertcat(ff * dv_r + cfg.k_v * (v_c - v), ff * dw_r + cfg.k_w * (w_c - w))
    return ca.Function(
        "leader_control", [t, q, dq, pose], [u], ["t", "q", "dq", "ref_pose"], ["u"]
    )


def reference_step_function(ref: Reference, dt: float) -> ca.Function:
    """CasADi twin of :func:`reference_step`: ``(t, pose[3]) -> pose_next[3]`` over ``dt``."""
    t, pose = ca.SX.sym("t"), ca.SX.sym("pose", 3)

    def f(p: ca.SX, tau: ca.SX) -> ca.SX:
        v, _ = _signal_sx(ref.v, tau)
        w, _ = _signal_sx(ref.w, tau)
        return ca.vertcat(v * ca.cos(p[2]), v * ca.sin(p[2]), w)

    h = 0.5 * dt
    k1 = f(pose, t)
    k2 = f(pose + h * k1, t + h)
    k3 = f(pose + h * k2, t + h)
    k4 = f(pose + dt * k3, t + dt)
    nxt = pose + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function("reference_step", [t, pose], [nxt], ["t", "pose"], ["pose_next"])

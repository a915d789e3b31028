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

Command bounds: the inner loop tracks ``sat(v_c, v_max)`` and ``sat(w_c, w_max)``
(``sat(z, b) = min(b, max(-b, z))``), so a tracker far from its reference (a
disturbed leader that has lost it) commands at most ``v_max`` [m/s] and ``w_max``
[rad/s] and cannot run away. The defaults (``v_max = 2 m/s``, ``w_max = 4 rad/s``)
do not bind in the paper's scenarios over their 20 s: there ``|v_c| <= 1.13 m/s``
and ``|w_c| <= 1.24 rad/s`` (line-sine and line-circle, every controller).

Inner loop (the plant of eq. 3 takes accelerations ``u = [alpha, beta]``):
``alpha = ff * dv_r + k_v (v_c - v)``, ``beta = ff * dw_r + k_w (w_c - w)`` with the
measured ``v = xdot cos theta + ydot sin theta`` and ``w = thetadot``. The
feedforward (``ff = 1`` if ``LeaderConfig.feedforward``) is the reference's
acceleration, which equals ``dv_c/dt``, ``dw_c/dt`` once the errors vanish.

Default gains (``LeaderConfig``): ``k0 = 4 s/m^2``, ``q = (2, 4) 1/s``,
``p = (0.05 m/s, 0.1 rad/s)``, ``phi = 0.02``, ``k_v = k_w = 20 1/s``
(inner loop 5x faster than the fastest outer pole), ``den_min = 0.5``,
``v_max = 2 m/s``, ``w_max = 4 rad/s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, overload

import casadi as ca
import numpy as np

from runtime.base.angles import wrap_angle_mx
from runtime.base.config import Table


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
    v_max: float = 2.0  # bound of |v_c| [m/s]
    w_max: float = 4.0  # bound of |w_c| [rad/s]

    def __post_init__(self) -> None:
        if len(self.q) != 2 or len(self.p) != 2:
            raise ValueError("q and p need two entries each")
        vals = {
            "k0": self.k0,
            "k_v": self.k_v,
            "k_w": self.k_w,
            "den_min": self.den_min,
            "v_max": self.v_max,
            "w_max": self.w_max,
        }
        vals |= {"q[0]": self.q[0], "q[1]": self.q[1]}
        for name, v in vals.items():
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if min(self.p) < 0 or not (math.isfinite(self.phi) and self.phi >= 0):
            raise ValueError("p must be >= 0 and phi a finite number >= 0")

    @classmethod
    def from_mapping(
        cls,
        data: object,
        *,
        source: object = "<mapping>",
        prefix: str = "leader_controller",
    ) -> LeaderConfig:
        """Build from a TOML table of the fields (all optional): ``k0``, ``k_v``, ``k_w``,
        ``den_min``, ``v_max`` [m/s], ``w_max`` [rad/s] numbers > 0, ``q``, ``p`` lists
        of two numbers, ``phi`` a number, ``feedforward`` true or false. Errors are
        :class:`InputFileError` naming ``source`` and the dotted key."""
        keys = ("k0", "q", "p", "phi", "k_v", "k_w", "feedforward", "den_min", "v_max", "w_max")
        t = Table(data, source, prefix, allowed=keys, pi_multiples=True)
        kw: dict[str, Any] = {}
        for k in ("k0", "k_v", "k_w", "den_min", "v_max", "w_max"):
            if k in t:
                kw[k] = t.number(k, above=0.0)
        for k in ("q", "p"):
            if k in t:
                kw[k] = t.vector(k, 2, what=f"[{k}_1, {k}_2]")
        if "phi" in t:
            kw["phi"] = t.number("phi")
        if "feedforward" in t:
            kw["feedforward"] = t.boolean("feedforward")
        try:
            return cls(**kw)
        except ValueError as exc:
            raise t.error(None, str(exc)) from None


# --------------------------------------------------------------------------- CasADi


def _signal_sx(sig: Signal, t: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``(value, rate)`` of a :class:`Signal` at the symbolic time ``t``."""
    arg = sig.omega * t + sig.phase
    return sig.offset + sig.amplitude * ca.sin(arg), sig.amplitude * sig.omega * ca.cos(arg)


def _sw_sx(z: ca.SX, phi: float) -> ca.SX:
    if phi == 0.0:
        return ca.sign(z)
    return ca.fmin(1.0, ca.fmax(-1.0, z / phi))


def _velocity_command_sx(
    ref: Reference, cfg: LeaderConfig, t: ca.SX, q: ca.SX, w: ca.SX, pose: ca.SX
) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """``(v_c, w_c, dv_r, dw_r)``: the outer kinematic sliding mode loop and the command
    bounds of the module docstring, ``w`` the measured yaw rate."""
    v_r, dv_r = _signal_sx(ref.v, t)
    w_r, dw_r = _signal_sx(ref.w, t)
    c, s = ca.cos(q[2]), ca.sin(q[2])
    ddx, ddy = pose[0] - q[0], pose[1] - q[1]
    e_x, e_y = c * ddx + s * ddy, -s * ddx + c * ddy
    e_th = wrap_angle_mx(pose[2] - q[2])
    g = cfg.k0 * v_r * e_y
    sigma1 = e_x
    sigma2 = e_th + ca.atan(g)
    a_y = cfg.k0 * v_r / (1.0 + g * g)
    a_v = cfg.k0 * e_y / (1.0 + g * g)
    v_c = v_r * ca.cos(e_th) + w * e_y + cfg.q[0] * sigma1 + cfg.p[0] * _sw_sx(sigma1, cfg.phi)
    num = w_r + a_y * v_r * ca.sin(e_th) + a_v * dv_r + cfg.q[1] * sigma2
    num += cfg.p[1] * _sw_sx(sigma2, cfg.phi)
    w_c = num / ca.fmax(1.0 + a_y * e_x, cfg.den_min)
    v_c = ca.fmin(cfg.v_max, ca.fmax(-cfg.v_max, v_c))
    w_c = ca.fmin(cfg.w_max, ca.fmax(-cfg.w_max, w_c))
    return v_c, w_c, dv_r, dw_r


def leader_control_function(ref: Reference, cfg: LeaderConfig) -> ca.Function:
    """The leader's input ``u = [alpha, beta]`` for eq. 3, with the reference signals built in.

    ``leader_control(t, q[3], dq[3], ref_pose[3]) -> u[2]``: the outer kinematic
    sliding mode loop, the command bounds and the inner loop of the module docstring,
    ``v_r``, ``w_r`` and their rates evaluated at ``t``. ``tests/oracles/leader.py`` writes the law
    again in NumPy; the tests hold the two to 1e-12.
    """
    t = ca.SX.sym("t")
    q, dq, pose = ca.SX.sym("q", 3), ca.SX.sym("dq", 3), ca.SX.sym("ref_pose", 3)
    v_c, w_c, dv_r, dw_r = _velocity_command_sx(ref, cfg, t, q, dq[2], pose)
    c, s = ca.cos(q[2]), ca.sin(q[2])
    v = dq[0] * c + dq[1] * s
    w = dq[2]
    ff = 1.0 if cfg.feedforward else 0.0
    u = ca.vertcat(ff * dv_r + cfg.k_v * (v_c - v), ff * dw_r + cfg.k_w * (w_c - w))
    return ca.Function("leader_control", [t, q, dq, pose], [u], ["t", "q", "dq", "ref_pose"], ["u"])


def leader_velocity_function(ref: Reference, cfg: LeaderConfig) -> ca.Function:
    """The leader's input ``u = [v, w]`` for eq. 1 (a first-order model): the velocity
    command of the outer loop, bounded, with no inner loop.

    ``leader_velocity(t, q[3], dq[3], ref_pose[3]) -> u[2]``, ``dq[2]`` the measured yaw
    rate (the same signature as :func:`leader_control_function`).
    """
    t = ca.SX.sym("t")
    q, dq, pose = ca.SX.sym("q", 3), ca.SX.sym("dq", 3), ca.SX.sym("ref_pose", 3)
    v_c, w_c, _, _ = _velocity_command_sx(ref, cfg, t, q, dq[2], pose)
    return ca.Function(
        "leader_velocity",
        [t, q, dq, pose],
        [ca.vertcat(v_c, w_c)],
        ["t", "q", "dq", "ref_pose"],
        ["u"],
    )


def reference_step_function(ref: Reference, dt: float) -> ca.Function:
    """One RK4 step of eq. 1 for the reference unicycle: ``(t, pose[3]) -> pose_next[3]``,
    from ``t`` to ``t + dt``."""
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

"""NumPy oracle of the nominal feed-forward of ``ra-smc-ff``: ``d_0 = L u_i + F`` (eq. 7-8).

Eq. (7) says ``ddx = G (I + Delta_k) u_k + L (I + Delta_i) u_i + F + P`` for
``x = [l, psi]`` of eq. (4)-(6). With ``u_k = 0``, ``Delta = 0`` and ``pi = 0`` (so
``P = 0``) the output's acceleration is exactly ``d_0 = L u_i + F``. This oracle
computes that acceleration without any symbolic algebra: both robots' accelerations
from eq. (3) by hand (:func:`tests.oracles.plant.robot_rhs`), the poses moved along
``q(tau) = q + tau dq + tau^2 / 2 ddq`` (the path with the same position, rate and
acceleration at ``tau = 0``), ``x(q(tau))`` from the geometry of eq. (4)-(6) in NumPy, and
the second derivative at ``tau = 0`` by a central difference. It checks the generated
``uncertainty_d`` at ``Delta = 0, pi = 0`` (:func:`runtime.control.sliding_mode.nominal_d_function`)
to about ``1e-7`` (the difference's truncation and rounding), for the paper's model
(eq. 3 without lateral damping).
"""

from __future__ import annotations

import math

import numpy as np

from runtime.base.angles import wrap_angle
from tests.oracles.plant import robot_rhs


def relative_output(q_i: np.ndarray, q_k: np.ndarray, r: float) -> np.ndarray:
    """``[l, psi]`` of eq. (4)-(6): ``e = p_i - (p_k + r [cos, sin](theta_k))``,
    ``l = |e|``, ``psi = pi + atan2(e_y, e_x) - theta_i``."""
    ex = q_i[0] - (q_k[0] + r * math.cos(q_k[2]))
    ey = q_i[1] - (q_k[1] + r * math.sin(q_k[2]))
    return np.array([math.hypot(ex, ey), math.pi + math.atan2(ey, ex) - q_i[2]])


def nominal_d(
    leader: np.ndarray, follower: np.ndarray, u_i: np.ndarray, r: float, h: float = 1e-4
) -> np.ndarray:
    """``d_0 = L u_i + F`` of states ``[x, y, theta, xdot, ydot, thetadot]`` and the
    leader's input ``u_i``: ``ddx`` with ``u_k = 0``, ``Delta = 0``, ``pi = 0`` (module
    docstring)."""
    leader = np.asarray(leader, dtype=float)
    follower = np.asarray(follower, dtype=float)
    acc_i = robot_rhs(leader, np.asarray(u_i, dtype=float))[3:]
    acc_k = robot_rhs(follower, (0.0, 0.0))[3:]

    def x_at(tau: float) -> np.ndarray:
        q_i = leader[:3] + tau * leader[3:] + 0.5 * tau * tau * acc_i
        q_k = follower[:3] + tau * follower[3:] + 0.5 * tau * tau * acc_k
        return relative_output(q_i, q_k, r)

    x_m, x_0, x_p = x_at(-h), x_at(0.0), x_at(h)
    first = x_p - x_0
    second = x_0 - x_m
    first[1], second[1] = wrap_angle(first[1]), wrap_angle(second[1])  # psi crosses +-pi
    return (first - second) / (h * h)

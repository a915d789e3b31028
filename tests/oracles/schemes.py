"""NumPy oracle of the l-l scheme and the first-order l-psi model (by hand from eq. 1, 4-6).

Geometry: the follower's castor ``p_bar_k = p_k + r (cos theta_k, sin theta_k)``, the
separation to a reference robot ``e = p_m - p_bar_k``, its norm ``l``. Input part of the
castor's motion: order 2 ``alpha (c, s) + beta r (-s, c)`` (eq. 3), order 1
``v (c, s) + w r (-s, c)`` (eq. 1); the rows of G are what that does to ``l`` (and, for
l-psi, to ``psi = pi + atan2(e_y, e_x) - theta_i``, wrapped to ``(-pi, pi]`` as the
generated relative state gives it). The laws are those of
docs/kinematic.md and runtime/control/law.py, written again with the fuzzy oracle's
``xi`` and NumPy's sums (equal to the product to rounding).
"""

from __future__ import annotations

import math

import numpy as np

from runtime.base.angles import wrap_angle
from runtime.control.fuzzy import FuzzyConfig
from runtime.control.sliding_mode import ControllerConfig
from tests.oracles import controller as oc
from tests.oracles import fuzzy


def separation(q_m: np.ndarray, q_k: np.ndarray, r: float) -> np.ndarray:
    """``e = p_m - p_bar_k``."""
    c, s = math.cos(q_k[2]), math.sin(q_k[2])
    return np.array([q_m[0] - q_k[0] - r * c, q_m[1] - q_k[1] - r * s])


def separation_rate(dq_m: np.ndarray, q_k: np.ndarray, dq_k: np.ndarray, r: float) -> np.ndarray:
    c, s = math.cos(q_k[2]), math.sin(q_k[2])
    return np.array([dq_m[0] - dq_k[0] + r * dq_k[2] * s, dq_m[1] - dq_k[1] - r * dq_k[2] * c])


def g_row_distance(e: np.ndarray, theta_k: float, r: float) -> np.ndarray:
    """What the follower's input does to ``dl/dt`` (order 1) or ``d2l/dt2`` (order 2)."""
    c, s = math.cos(theta_k), math.sin(theta_k)
    l = float(np.hypot(*e))
    return -np.array([e[0] * c + e[1] * s, r * (e[1] * c - e[0] * s)]) / l


def ll_state(q_i, dq_i, q_j, dq_j, q_k, dq_k, r) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x = [l_ik, l_jk]``, ``dx`` and ``G`` of the l-l scheme."""
    x, dx, G = [], [], []
    for q_m, dq_m in ((q_i, dq_i), (q_j, dq_j)):
        e, de = separation(q_m, q_k, r), separation_rate(dq_m, q_k, dq_k, r)
        l = float(np.hypot(*e))
        x.append(l)
        dx.append(float(e @ de) / l)
        G.append(g_row_distance(e, q_k[2], r))
    return np.array(x), np.array(dx), np.array(G)


def kinematic_state(q_i, q_k, r) -> tuple[np.ndarray, np.ndarray]:
    """``x = [l, psi]`` and ``G`` of the first-order l-psi model (``dx = G u_k + ...``)."""
    e = separation(q_i, q_k, r)
    l = float(np.hypot(*e))
    psi = float(wrap_angle(math.pi + math.atan2(e[1], e[0]) - q_i[2]))  # generated: wrapped
    c, s = math.cos(q_k[2]), math.sin(q_k[2])
    row_psi = np.array([e[1] * c - e[0] * s, -r * (e[1] * s + e[0] * c)]) / l**2
    return np.array([l, psi]), np.vstack([g_row_distance(e, q_k[2], r), row_psi])


def ll_step(x, dx, x_d, G, Theta, T, cfg: ControllerConfig, fcfg: FuzzyConfig):
    """Eq. 16-21 on the l-l outputs: ``(u, s, d_hat, Theta_next)``."""
    x_e = np.asarray(x) - np.asarray(x_d)
    s = np.asarray(dx) + np.asarray(cfg.lam) * x_e
    xi = fuzzy.basis(np.concatenate([x, dx]), fcfg)
    dh = fuzzy.d_hat(Theta, xi) if cfg.compensated else np.zeros(2)
    u = oc.control_law(np.linalg.inv(G), dh, s, dx, cfg)
    return u, s, dh, oc.adapt(Theta, xi, s, T, cfg)


def first_order_step(x, x_d, G, Theta, T, cfg: ControllerConfig, fcfg: FuzzyConfig):
    """The first-order law of docs/kinematic.md: ``s = x_e``,
    ``u = G^{-1} (-d_hat - kappa s - eta sw(s))``, eq. 21 on ``s``; FIS ``[x, s]`` (psi on
    the branch around ``psi^d`` for the continuous psi input)."""
    s = np.array([x[0] - x_d[0], float(wrap_angle(x[1] - x_d[1]))])
    psi_a = x_d[1] + s[1] if fcfg.psi_input == "continuous" else x[1]  # as the paper's law
    xi = fuzzy.basis(np.array([x[0], psi_a, s[0], s[1]]), fcfg)
    dh = fuzzy.d_hat(Theta, xi) if cfg.compensated else np.zeros(2)
    bracket = dh + np.asarray(cfg.kappa) * s + np.asarray(cfg.eta) * oc.switching(s, cfg)
    return -np.linalg.solve(G, bracket), s, dh, oc.adapt(Theta, xi, s, T, cfg)

"""NumPy oracle of the follower's controller step (paper eq. 13, 16, 19, 20, 21).

Glossary (per leader-follower pair): ``x = [l, psi]`` and ``dx`` the relative
state and its rate (eq. 8); ``x_d`` the constant desired state, so ``dx_e = dx``;
``x_e = x - x_d`` with the psi entry wrapped to ``(-pi, pi]``; ``s = dx_e + lambda
x_e`` (eq. 16); ``delta = -lambda x_e`` (eq. 19) and ``ddelta = -lambda dx_e``;
``u = -G^{-1} [d_hat - ddelta + kappa s + eta sign(s)]`` (eq. 20, ``sat(s / phi_b)``
for ``ra-smc-sat``, ``d_hat = 0`` for ``smc``, ``d_hat + d_0`` for ``ra-smc-ff`` with the
nominal ``d_0 = L u_i + F`` given, :mod:`tests.oracles.feedforward`); forward Euler of
eq. 21, ``Theta_{n+1} = Theta_n + T xi s^T diag(1/Gamma)`` (not for ``smc``). The FIS
input is ``[l, psi_a, dl, dpsi]`` with ``psi_a = psi^d + wrap(psi - psi^d)`` for the
continuous psi input (:func:`fis_input`), ``psi`` for the wrapped one.

It forms ``xi`` (:mod:`tests.oracles.fuzzy`) and uses NumPy's sums, so it agrees
with the product (:func:`runtime.control.sliding_mode.controller_step_function`, whose sums
run in the exported C's order) to rounding, not bit for bit.

Every function works on one follower (vectors ``(2,)``, ``G_inv (2, 2)``,
``Theta (M, 2)``) or batched over followers with a leading axis ``N``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from runtime.base.angles import wrap_angle
from runtime.control.fuzzy import FuzzyConfig
from runtime.control.sliding_mode import ControllerConfig
from tests.oracles import fuzzy


def formation_error(
    x: np.ndarray, dx: np.ndarray, x_d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``x_e = x - x_d`` (psi entry wrapped) and ``dx_e = dx`` (constant ``x_d``), eq. 16."""
    x_e = np.asarray(x, dtype=float) - np.asarray(x_d, dtype=float)
    x_e = np.stack([x_e[..., 0], wrap_angle(x_e[..., 1])], axis=-1)
    return x_e, np.asarray(dx, dtype=float)


def sliding_surface(x_e: np.ndarray, dx_e: np.ndarray, cfg: ControllerConfig) -> np.ndarray:
    """``s = dx_e + lambda x_e`` (eq. 16); ``(..., 2)``."""
    return np.asarray(dx_e, float) + np.asarray(cfg.lam) * np.asarray(x_e, float)


def reference_vector(x_e: np.ndarray, cfg: ControllerConfig) -> np.ndarray:
    """``delta = dx_d - lambda x_e`` with ``dx_d = 0`` (eq. 19)."""
    return -np.asarray(cfg.lam) * np.asarray(x_e, float)


def reference_rate(dx_e: np.ndarray, cfg: ControllerConfig) -> np.ndarray:
    """``ddelta = ddx_d - lambda dx_e = -lambda dx_e`` (derivative of eq. 19)."""
    return -np.asarray(cfg.lam) * np.asarray(dx_e, float)


def switching(s: np.ndarray, cfg: ControllerConfig) -> np.ndarray:
    """``sign(s)`` (eq. 20), or ``sat(s / phi_b)`` for ``ra-smc-sat``."""
    s = np.asarray(s, dtype=float)
    if cfg.saturated:
        return np.clip(s / cfg.boundary, -1.0, 1.0)
    return np.sign(s)


def control_law(
    G_inv: np.ndarray,
    d_hat: np.ndarray,
    s: np.ndarray,
    dx_e: np.ndarray,
    cfg: ControllerConfig,
) -> np.ndarray:
    """``u = -G^{-1} [d_hat - ddelta + kappa s + eta sign(s)]`` (eq. 20).

    For ``smc`` ``d_hat`` is ignored (taken as 0); for ``ra-smc-ff`` it is the total
    estimate ``d_hat + d_0``. ``G_inv``: ``(..., 2, 2)``; the others ``(..., 2)``.
    """
    s = np.asarray(s, dtype=float)
    comp = np.asarray(d_hat, dtype=float) if cfg.compensated else np.zeros_like(s)
    bracket = (
        comp
        - reference_rate(dx_e, cfg)
        + np.asarray(cfg.kappa) * s
        + np.asarray(cfg.eta) * switching(s, cfg)
    )
    return -np.einsum("...ij,...j->...i", np.asarray(G_inv, dtype=float), bracket)


def adapt(
    Theta: np.ndarray,
    xi: np.ndarray,
    s: np.ndarray,
    T: float,
    cfg: ControllerConfig,
) -> np.ndarray:
    """One forward-Euler step of the adaptive law ``cfg.adaptation`` (docs/adaptation.md).

    ``"paper"`` (eq. 21): ``Theta + T xi s^T diag(1/Gamma)``; ``"sigma"``: the same
    minus ``T sigma Theta``; ``"projection"``: the paper's step, then every column
    outside the ball ``|Theta_q| <= bound`` replaced by its nearest point on the ball.
    ``Theta``: ``(..., M, 2)``; ``xi``: ``(..., M)``; ``s``: ``(..., 2)``. Returns a
    new array; ``smc`` returns ``Theta`` unchanged (a copy).
    """
    theta = np.asarray(Theta, dtype=float)
    if not cfg.compensated:
        return theta.copy()
    rate = (
        np.asarray(xi, float)[..., :, None]
        * (np.asarray(s, float) / np.asarray(cfg.gamma))[..., None, :]
    )
    nxt = theta + T * rate
    if cfg.adaptation == "sigma":
        nxt = nxt - T * cfg.sigma * theta
    elif cfg.adaptation == "projection":
        norm = np.linalg.norm(nxt, axis=-2, keepdims=True)
        nxt = np.where(norm > cfg.bound, nxt * (cfg.bound / np.maximum(norm, cfg.bound)), nxt)
    return nxt


class ControllerOutput(NamedTuple):
    """One controller step: the input and what the figures and metrics log."""

    u: np.ndarray  # (..., 2) follower input [alpha, beta] (eq. 20)
    s: np.ndarray  # (..., 2) sliding surface (eq. 16)
    d_hat: np.ndarray  # (..., 2) estimate of d used in u (eq. 13; + d_0 for ra-smc-ff; 0 smc)
    xi: np.ndarray  # (..., M) fuzzy basis (eq. 11)
    Theta_next: np.ndarray  # (..., M, 2) parameters for the next step (eq. 21)
    x_e: np.ndarray  # (..., 2) tracking error, psi wrapped


def fis_input(
    x: np.ndarray, dx: np.ndarray, x_d: np.ndarray, fuzzy_cfg: FuzzyConfig | None = None
) -> np.ndarray:
    """``a = [l, psi_a, dl, dpsi]`` (§3.1): ``psi_a = psi^d + wrap(psi - psi^d)`` for the
    continuous psi input (the default), ``psi`` for ``psi_input = "wrapped"``."""
    x = np.asarray(x, dtype=float)
    a = np.concatenate([x, np.asarray(dx, dtype=float)], axis=-1)
    if (fuzzy_cfg or FuzzyConfig()).psi_input == "continuous":
        psi_d = np.asarray(x_d, dtype=float)[..., 1]
        a[..., 1] = psi_d + wrap_angle(x[..., 1] - psi_d)
    return a


def controller_step(
    x: np.ndarray,
    dx: np.ndarray,
    x_d: np.ndarray,
    G_inv: np.ndarray,
    Theta: np.ndarray,
    T: float,
    cfg: ControllerConfig,
    fuzzy_cfg: FuzzyConfig | None = None,
    d_0: np.ndarray | None = None,
) -> ControllerOutput:
    """Eq. 13, 16, 19, 20, 21 in order for one follower ``(2,)`` or many ``(N, 2)``.

    The FIS input is :func:`fis_input` (the relative state, §3.1); ``d_0`` the nominal
    ``L u_i + F`` that ``ra-smc-ff`` adds to ``d_hat`` (required for it).
    """
    x = np.asarray(x, dtype=float)
    dx = np.asarray(dx, dtype=float)
    single = x.ndim == 1
    a = fis_input(x, dx, x_d, fuzzy_cfg)
    xi = fuzzy.basis_batch(np.atleast_2d(a), fuzzy_cfg)
    if single:
        xi = xi[0]
    x_e, dx_e = formation_error(x, dx, x_d)
    s = sliding_surface(x_e, dx_e, cfg)
    dh = fuzzy.d_hat(Theta, xi) if cfg.compensated else np.zeros_like(s)
    if cfg.feedforward:
        if d_0 is None:
            raise ValueError("ra-smc-ff needs d_0")
        dh = dh + np.asarray(d_0, dtype=float)
    u = control_law(G_inv, dh, s, dx_e, cfg)
    return ControllerOutput(u, s, dh, xi, adapt(Theta, xi, s, T, cfg), x_e)

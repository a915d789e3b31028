"""NumPy oracle of the fuzzy basis and the FIS output (paper eq. 11-13).

``xi`` is computed separably, ``xi = kron(n_1, ..., n_m)`` with the per-input
normalised memberships ``n_p = mu_p / sum(mu_p)`` (the denominator of eq. 11
factorises under product inference), each ``n_p`` a max-shifted softmax of the
Gaussian exponents of eq. 12 so it stays finite far outside the centres. Rule
order: first input slowest, ``l = ((i_1 K + i_2) K + i_3) K + i_4``. The product
(:func:`runtime.control.fuzzy.basis_parts_sx`) never forms ``xi``; ``tests/runtime/test_fuzzy.py``
holds this oracle to a direct 625-rule evaluation and the product to this oracle.
"""

from __future__ import annotations

import numpy as np

from runtime.control.fuzzy import FuzzyConfig


def normalised_memberships(a: np.ndarray, cfg: FuzzyConfig) -> np.ndarray:
    """``n_p = mu_p / sum(mu_p)`` (eq. 12): ``(..., m) -> (..., m, K)``, rows sum to 1."""
    a = np.asarray(a, dtype=float)
    c = cfg.centre_array()
    o = cfg.width_array()
    z = -((a[..., :, None] - c) ** 2) / (2.0 * o**2)
    z = z - np.max(z, axis=-1, keepdims=True)
    e = np.exp(z)
    return e / np.sum(e, axis=-1, keepdims=True)


def basis_batch(a: np.ndarray, cfg: FuzzyConfig | None = None) -> np.ndarray:
    """Fuzzy basis vectors ``xi`` (eq. 11) for many inputs: ``(N, m) -> (N, M)``."""
    cfg = cfg or FuzzyConfig()
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[1] != cfg.n_inputs:
        raise ValueError(f"expected inputs of shape (N, {cfg.n_inputs}), got {a.shape}")
    n = normalised_memberships(a, cfg)  # (N, m, K)
    xi = n[:, 0, :]
    for p in range(1, cfg.n_inputs):
        # outer product, earlier inputs slower: (N, A) x (N, K) -> (N, A*K)
        xi = (xi[:, :, None] * n[:, p, None, :]).reshape(a.shape[0], -1)
    return xi


def basis(a: np.ndarray, cfg: FuzzyConfig | None = None) -> np.ndarray:
    """``xi(a)`` (eq. 11) of one input ``a = [l, psi, dl, dpsi]``: ``(m,) -> (M,)``."""
    a = np.asarray(a, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"expected a 1-D input, got shape {a.shape}")
    return basis_batch(a[None, :], cfg)[0]


def d_hat(theta: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``d_hat = Theta^T xi`` (eq. 13): ``(M, 2), (M,) -> (2,)``, or batched ``(N, ...)``."""
    return np.einsum("...mq,...m->...q", np.asarray(theta, float), np.asarray(xi, float))


def rule_levels(cfg: FuzzyConfig | None = None) -> np.ndarray:
    """The level index of every input in every rule, ``(M, m)``, rule order as in ``xi``."""
    cfg = cfg or FuzzyConfig()
    grids = np.indices((cfg.n_levels,) * cfg.n_inputs)
    return grids.reshape(cfg.n_inputs, -1).T

"""The truncated compensator's error against the full rule base (docs/truncation.md).

With ``[fuzzy] truncate = k`` each input ``p`` keeps ``k`` of its ``K`` levels
(:func:`runtime.control.fuzzy.kept_window`) and the basis is renormalised over the kept rules:
``xi'_l = xi_l / S`` on the kept rules, 0 elsewhere, ``xi`` the full basis of eq. 11 and
``S = prod_p (1 - r_p)`` its kept mass, ``r_p`` the share of input ``p``'s normalised
memberships (eq. 12) that is dropped. Then, per output ``q`` (docs/truncation.md)::

    d_hat_q - d_hat'_q = (1 - S) (D_q - d_hat'_q),   D_q the xi-mean of Theta_q off the
                                                      kept rules
    |d_hat_q - d_hat'_q| <= (1 - S) (max_l Theta_lq - min_l Theta_lq)
                         <= 2 (1 - S) ||Theta_q||_inf

and the adaptive law's step (eq. 21, forward Euler) differs by ``T s_q / Gamma_q (xi -
xi')``, each entry at most ``(1 - S) T |s_q| / Gamma_q`` and their sum ``2 (1 - S) T |s_q| /
Gamma_q``. :func:`dropped_mass` gives the ``r_p`` of an input, :func:`worst_dropped_mass`
their supremum over the real line, :func:`estimate_bound` the bound of one period.
"""

from __future__ import annotations

import numpy as np

from runtime.control.fuzzy import FuzzyConfig, kept_window


def exponents(cfg: FuzzyConfig, a: np.ndarray) -> np.ndarray:
    """``z_pj = -(a_p - c_pj)^2 / (2 o_pj^2)`` (eq. 12): ``(m,) -> (m, K)``."""
    c, o = cfg.centre_array(), cfg.width_array()
    return -((np.asarray(a, dtype=float)[:, None] - c) ** 2) / (2.0 * o * o)


def dropped_mass(cfg: FuzzyConfig, a: np.ndarray) -> np.ndarray:
    """``r_p``: the share of input ``p``'s memberships off its kept levels, ``(m,)``."""
    z = exponents(cfg, a)
    out = np.empty(cfg.n_inputs)
    for p in range(cfg.n_inputs):
        lo, hi = kept_window(z[p], cfg.n_kept)
        e = np.exp(z[p] - np.max(z[p]))
        out[p] = 1.0 - float(np.sum(e[lo : hi + 1])) / float(np.sum(e))
    return out


def kept_mass(cfg: FuzzyConfig, a: np.ndarray) -> float:
    """``S = prod_p (1 - r_p)``, the full basis's mass on the kept rules."""
    return float(np.prod(1.0 - dropped_mass(cfg, a)))


def worst_dropped_mass(cfg: FuzzyConfig, p: int, *, step: float | None = None) -> float:
    """``sup_a r_p(a)`` over a grid of input ``p`` with ``step`` (default: the smallest
    width over 100) from three widths below the lowest centre to three above the highest
    and the centres and midpoints themselves, where the paper's widths attain it
    (docs/truncation.md). Beyond the outer centres ``r_p`` only falls."""
    c, o = cfg.centre_array()[p], cfg.width_array()[p]
    h = float(np.min(o)) / 100.0 if step is None else step
    grid = np.arange(c.min() - 3.0 * o.max(), c.max() + 3.0 * o.max() + h, h)
    grid = np.concatenate([grid, c, (c[1:] + c[:-1]) / 2.0])
    a = np.zeros(cfg.n_inputs)
    worst = 0.0
    for x in grid:
        a[p] = x
        worst = max(worst, float(dropped_mass(cfg, a)[p]))
    return worst


def a_priori_factor(cfg: FuzzyConfig, *, step: float | None = None) -> float:
    """``1 - prod_p (1 - sup r_p)``: the kept mass's worst deficit over every input."""
    worst = [worst_dropped_mass(cfg, p, step=step) for p in range(cfg.n_inputs)]
    return 1.0 - float(np.prod([1.0 - r for r in worst]))


def estimate_bound(cfg: FuzzyConfig, a: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``(1 - S(a)) (max_l Theta_lq - min_l Theta_lq)`` per output ``q``, ``(2,)``: the bound
    on ``|d_hat_q - d_hat'_q|`` at input ``a`` with ``Theta`` (``M x 2``)."""
    theta = np.asarray(theta, dtype=float)
    spread = np.max(theta, axis=0) - np.min(theta, axis=0)
    return (1.0 - kept_mass(cfg, a)) * spread


def window_gap(cfg: FuzzyConfig, a: np.ndarray) -> float:
    """The smallest gap between two exponents :func:`~runtime.control.fuzzy.kept_window` compares
    at input ``a`` (the largest against the next for the top level, then each growth
    step's two sides), over the inputs: where it is within rounding, a controller in
    another real type may keep other levels (``inf`` for the full rule base)."""
    if not cfg.truncated:
        return float("inf")
    z = exponents(cfg, a)
    gap = float("inf")
    K = cfg.n_levels
    for p in range(cfg.n_inputs):
        zs = np.sort(z[p])
        gap = min(gap, float(zs[-1] - zs[-2]))
        top = int(np.argmax(z[p]))
        lo = hi = top
        for _ in range(cfg.n_kept - 1):
            if lo > 0 and hi < K - 1:
                gap = min(gap, abs(float(z[p][lo - 1] - z[p][hi + 1])))
            if lo > 0 and (hi == K - 1 or z[p][lo - 1] >= z[p][hi + 1]):
                lo -= 1
            else:
                hi += 1
    return gap

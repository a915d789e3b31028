"""The adaptive fuzzy compensator of one follower: ``d_hat`` (eq. 13) and its adaptive law
(eq. 21), as CasADi expressions shared by every controller of the project.

Glossary: ``Theta`` the ``M x 2`` FIS parameters, ``xi = kron(head, last)`` the fuzzy
basis (eq. 11; :func:`runtime.control.fuzzy.basis_parts_sx`, never formed), ``s`` the sliding
variable the law adapts on (eq. 16 for the second-order laws, ``s = x_e`` for the
first-order law of docs/kinematic.md), ``T`` the controller period, ``Gamma_q`` the gains
of eq. 21.

Rule ``l = k K + j``: ``d_hat_q = sum_j last_j (sum_k head_k Theta[l, q])`` (eq. 13), each
sum in ascending index; ``Theta_{n+1}[l, q] = Theta[l, q] + head_k (last_j (T s_q /
Gamma_q))`` (eq. 21, forward Euler). That is the order of
``templates/fsmc/controller.c.jinja``, so the C backend and the export compute these very
numbers.

The robust laws (docs/adaptation.md), forward Euler as eq. 21: ``"sigma"`` is
``Theta_{n+1}[l, q] = Theta[l, q] leak + head_k (last_j tg)``, ``leak = 1 - T sigma``
(one constant); ``"projection"`` takes the paper's ``Theta_{n+1}`` and scales a column
whose norm ``n_q = sqrt(sum_l Theta_{n+1}[l, q]^2)`` (ascending ``l``) exceeds the bound
``M`` by ``M / n_q`` (``M / max(n_q, M) = 1`` exactly inside the ball).
"""

from __future__ import annotations

from typing import Protocol

import casadi as ca

from runtime.control import fuzzy


class AdaptationGains(Protocol):
    """What the compensator reads of a controller's configuration."""

    @property
    def gamma(self) -> tuple[float, float]: ...
    @property
    def adaptation(self) -> str: ...
    @property
    def sigma(self) -> float: ...
    @property
    def bound(self) -> float: ...


def fuzzy_compensation(
    theta: ca.MX,
    fis_input: ca.MX,
    s: ca.MX,
    T: float,
    cfg: AdaptationGains,
    fuzzy_cfg: fuzzy.FuzzyConfig,
) -> tuple[ca.MX, ca.MX]:
    """``(d_hat[2], Theta_next[M x 2])`` of eq. 13 and eq. 21 (or its robust variant) for the
    FIS input ``fis_input`` and the sliding variable ``s`` (module docstring)."""
    parts_fn = fuzzy.basis_parts_function(fuzzy_cfg)
    K, H = fuzzy_cfg.n_levels, fuzzy_cfg.n_rules // fuzzy_cfg.n_levels
    head, last = parts_fn(fis_input)
    dh_q, next_q = [], []
    leak = 1.0 - T * cfg.sigma
    for q in range(2):
        acc = ca.mtimes(ca.reshape(theta[:, q], K, H), head)
        dh_q.append(ca.mtimes(last.T, acc))
        tg = T * (s[q] / cfg.gamma[q])
        if cfg.adaptation == "sigma":
            col = theta[:, q] * leak + ca.kron(head, last * tg)
        else:
            col = theta[:, q] + ca.kron(head, last * tg)
        if cfg.adaptation == "projection":
            n_q = ca.sqrt(ca.dot(col, col))
            col = col * (cfg.bound / ca.fmax(n_q, cfg.bound))
        next_q.append(col)
    return ca.vertcat(*dh_q), ca.horzcat(*next_q)


def group_compensation(
    theta: ca.MX, head: ca.MX, last: ca.MX, lt: ca.MX, cfg: AdaptationGains, T: float
) -> tuple[ca.MX, ca.MX]:
    """``(d_hat[2 x n], Theta_next[M x 2n])`` of :func:`fuzzy_compensation` for ``n``
    followers at once, for the laws ``"paper"`` and ``"sigma"``: ``theta`` holds every
    follower's two columns (``2f + q``), ``head`` (``K^(m-1) x n``) and ``last`` (``K x n``)
    each follower's factors of xi, ``lt`` (``K x 2n``) ``last tg_q`` of each column. The
    same products and sums in the same order, as a few vector operations of CasADi's virtual
    machine for the whole group:

    - ``acc_j = sum_k head_k Theta[k K + j, q]`` of every column at once:
      ``reshape(Theta, K, K^(m-1) 2n)`` times the block diagonal of the heads (``mtimes``
      adds in ascending ``k``, from an exact zero), then ``d_hat_q = sum_j last_j acc_j``
      (the products, then ``1^T`` times them: ascending ``j`` from an exact zero);
    - eq. 21: ``Theta[l, q] + (last_j tg_q) head_k`` (``leak Theta`` for ``"sigma"``), one
      ``mtimes`` of ``lt`` and the heads' block diagonal transposed, accumulated onto
      ``Theta`` (one product per entry; a product of two numbers is the same either way
      round)."""
    M, cols = theta.shape
    K = last.shape[0]
    H = M // K
    heads = ca.diagcat(*(head[:, c // 2] for c in range(cols)))  # (H cols) x cols
    flat = ca.reshape(theta, K, H * cols)
    acc = ca.mtimes(flat, heads)  # K x cols: acc[j, c] of column c
    lasts = ca.horzcat(*(last[:, c // 2] for c in range(cols)))
    dh = ca.mtimes(ca.MX(ca.DM.ones(1, K)), lasts * acc)  # 1 x cols
    base = flat * (1.0 - T * cfg.sigma) if cfg.adaptation == "sigma" else flat
    theta_next = ca.reshape(ca.mac(lt, heads.T, base), M, cols)
    return ca.reshape(dh, 2, cols // 2), theta_next

"""The follower's control law for every scheme and order, parametrised by the model's
generated functions (CasADi).

Second order (accelerations in, eq. 3), the paper's law of eq. 16-21 on the outputs
``x = [x_1, x_2]`` of the scheme (l-psi: ``[l, psi]``; l-l: ``[l_ik, l_jk]``,
:mod:`runtime.control.ll_scheme`):

- ``x_e = x - x^d`` (the psi entry wrapped to ``(-pi, pi]`` for l-psi, eq. 16 text; both
  entries distances for l-l), ``s = dx_e + lambda x_e`` (eq. 16),
  ``u = -G^{-1} [d_hat + lambda dx_e + kappa s + eta sw(s)]`` (eq. 19-20, constant
  ``x^d``), ``d_hat = Theta^T xi(a)`` (eq. 13) with ``a = [x_1, x_2', dx_1, dx_2]``
  (``x_2'`` the psi input of :func:`runtime.control.fuzzy.fis_psi` for l-psi, ``x_2`` for l-l) and
  the adaptive law of eq. 21 on ``s``.

First order (velocities in, eq. 1; docs/kinematic.md), either scheme:

- ``dx = G u_k + d``, sliding variable ``s = x_e``,
  ``u = G^{-1} (dx^d - d_hat - kappa s - eta sw(s))`` with ``dx^d = 0``, the adaptive law
  of eq. 21 on this ``s``, FIS inputs ``a = [x_1, x_2', s_1, s_2]`` (rates are not
  measured at order 1).

``sw`` is ``sign`` (``ra-smc``, ``smc``, ``ra-smc-ff``) or ``sat(s / phi_b)``
(``ra-smc-sat``); ``smc`` has ``d_hat = 0`` and no adaptation; ``ra-smc-ff`` adds the
nominal ``d_0`` (the model's ``d`` at ``Delta = 0``, ``pi = 0``: ``sum_m L_m u_m + F``,
``F = 0`` at order 1; :func:`nominal_d_of`) to the FIS output. ``d_hat`` and
``Theta_{n+1}`` come from :func:`runtime.control.compensator.fuzzy_compensation`, in the order of
operations of the exported C, so the C backend gives the same bits.

One signature, whatever the scheme and order: ``(Q_ref[3 x n], dQ_ref[3 x n], q_k, dq_k,
x_d, Theta, r, U_ref[2 x n]) -> u, s, d_hat, Theta_next, x``, ``n`` the reference robots
(1 or 2), the rates ignored at order 1, ``U_ref`` the reference robots' inputs as the
follower received them (``ra-smc-ff`` only). For the l-psi scheme (``n = 1``) it is the
paper's ``(q_i, dq_i, q_k, dq_k, x_d, Theta, r, u_i)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, Protocol

import casadi as ca

from runtime.base.angles import Symbolic, wrap_angle_mx
from runtime.control import fuzzy
from runtime.control.compensator import (
    AdaptationGains,
    fuzzy_compensation,
    group_compensation,
)
from runtime.model.functions import SchemeFunctions

#: The variants this law implements (the names of :data:`runtime.control.sliding_mode.VARIANTS`).
LAW_VARIANTS: tuple[str, ...] = ("ra-smc", "smc", "ra-smc-sat", "ra-smc-ff")
IN = ["Q_ref", "dQ_ref", "q_k", "dq_k", "x_d", "Theta", "r", "U_ref"]
OUT = ["u", "s", "d_hat", "Theta_next", "x"]


class LawGains(AdaptationGains, Protocol):
    """The gains and variant of the law (:class:`runtime.control.sliding_mode.ControllerConfig`)."""

    @property
    def variant(self) -> str: ...

    @property
    def lam(self) -> tuple[float, float]: ...

    @property
    def kappa(self) -> tuple[float, float]: ...

    @property
    def eta(self) -> tuple[float, float]: ...

    @property
    def boundary(self) -> float: ...

    @property
    def compensated(self) -> bool: ...

    @property
    def feedforward(self) -> bool: ...

    @property
    def saturated(self) -> bool: ...


@dataclass(frozen=True)
class LawModel:
    """What the law needs of a model: its scheme and order, the generated
    ``relative_state`` and ``G_inv``, and (``ra-smc-ff``) the nominal ``d_0``."""

    scheme: str
    order: int
    relative_state: ca.Function
    G_inv: ca.Function
    nominal_d: ca.Function | None = None

    @property
    def n_references(self) -> int:
        return 1 if self.scheme == "l-psi" else 2


def pose_args(
    model: LawModel | SchemeFunctions, Q: Symbolic, dQ: Symbolic, q_k: Symbolic, dq_k: Symbolic
) -> list:
    """The generated functions' leading arguments: per reference robot its pose and (order
    2) rates, then the follower's."""
    args: list = []
    for m in range(model.n_references):
        args += [Q[:, m], dQ[:, m]] if model.order == 2 else [Q[:, m]]
    return args + ([q_k, dq_k] if model.order == 2 else [q_k])


def nominal_d_of(funcs: SchemeFunctions) -> ca.Function:
    """``nominal_d(q_i, [dq_i,] [q_j, [dq_j,]] q_k, [dq_k,] u_i, [u_j,] r) -> d_0`` (the
    poses and rates as the model's functions take them): the model's ``uncertainty_d`` at
    ``Delta = 0`` and ``pi = 0`` (so ``u_k`` drops out), one SX Function, the same graph in
    the Python step and in the controller's C."""
    n = funcs.n_references
    robots = [*"ij"[:n], "k"]
    poses: list[ca.SX] = []
    for m in robots:
        poses.append(ca.SX.sym(f"q_{m}", 3))
        if funcs.order == 2:
            poses.append(ca.SX.sym(f"dq_{m}", 3))
    us = [ca.SX.sym(f"u_{m}", 2) for m in robots[:-1]]
    r = ca.SX.sym("r")
    z2, z3 = ca.SX.zeros(2, 1), ca.SX.zeros(3, 1)
    d0 = funcs.uncertainty_d(*poses, *us, z2, *([z2] * (n + 1)), *([z3] * (n + 1)), r)
    d0 = d0[0] if isinstance(d0, list | tuple) else d0
    inputs = [*poses, *us, r]
    names = [str(v[0]).rsplit("_", 1)[0] if v.numel() > 1 else str(v) for v in inputs]
    return ca.Function("nominal_d", inputs, [d0], names, ["d_0"])


@dataclass(frozen=True)
class LawHead(Generic[Symbolic]):
    """What every form of the law computes first, on MX or SX symbols alike (CasADi's
    operations are the same on both): the generated functions' arguments ``args``
    (:func:`pose_args`), ``G^{-1}``, the outputs ``x = [x_1, x_2]``, the sliding variable
    ``s`` (eq. 16; ``x_e`` at order 1), ``dx_e`` (order 2, else None), the FIS input ``a``
    (eq. 11-12), ``sw(s)`` and the gains ``lambda, kappa, eta`` as constants."""

    args: list
    ginv: Symbolic
    x: Symbolic
    s: Symbolic
    dx_e: Symbolic | None
    fis_input: Symbolic
    sw: Symbolic
    lam: ca.DM
    kappa: ca.DM
    eta: ca.DM


def law_head(
    model: LawModel,
    cfg: LawGains,
    fuzzy_cfg: fuzzy.FuzzyConfig,
    poses: tuple[Symbolic, Symbolic, Symbolic, Symbolic],
    x_d: Symbolic,
    r: Symbolic,
) -> LawHead[Symbolic]:
    """The head of the law (module docstring) on the symbols ``poses = (Q_ref, dQ_ref, q_k,
    dq_k)``, ``x_d`` and ``r``: the relative state, ``G^{-1}``, ``x_e`` (the psi entry
    wrapped for l-psi, eq. 16 text), ``s``, the FIS input and ``sw(s)``."""
    args = pose_args(model, *poses)
    rel = model.relative_state(*args, r)
    ginv = model.G_inv(*args, r)
    ginv = ginv[0] if isinstance(ginv, list | tuple) else ginv
    lpsi = model.scheme == "l-psi"
    err2 = wrap_angle_mx(rel[1] - x_d[1]) if lpsi else rel[1] - x_d[1]
    x_e = ca.vertcat(rel[0] - x_d[0], err2)
    a2 = fuzzy.fis_psi(rel[1], x_d[1], fuzzy_cfg) if lpsi else rel[1]
    lam, kappa, eta = (ca.DM(list(v)) for v in (cfg.lam, cfg.kappa, cfg.eta))
    dx_e = None
    if model.order == 2:
        dx_e = ca.vertcat(rel[2], rel[3])
        s = dx_e + lam * x_e
        fis_input = ca.vertcat(rel[0], a2, rel[2], rel[3])
    else:
        s = x_e
        fis_input = ca.vertcat(rel[0], a2, s[0], s[1])
    if cfg.saturated:
        sw = ca.fmin(ca.fmax(s / cfg.boundary, -1.0), 1.0)
    else:
        sw = ca.sign(s)
    x = ca.vertcat(rel[0], rel[1])
    return LawHead(args, ginv, x, s, dx_e, fis_input, sw, lam, kappa, eta)


def _nominal(model: LawModel, head: LawHead[Symbolic], U: Symbolic, r: Symbolic) -> Symbolic:
    """``d_0`` of ``ra-smc-ff``: the model's nominal ``d`` at the references' inputs ``U``."""
    assert model.nominal_d is not None
    d0 = model.nominal_d(*head.args, *(U[:, m] for m in range(model.n_references)), r)
    return d0[0] if isinstance(d0, list | tuple) else d0


def law_function(
    model: LawModel,
    T: float,
    cfg: LawGains,
    fuzzy_cfg: fuzzy.FuzzyConfig,
    names: tuple[str, list[str]] = ("follower_step", IN),
) -> ca.Function:
    """One follower's controller step for ``model``'s scheme and order (module docstring)
    with ``T`` and the gains baked in; ``names``: the Function's name and its inputs'."""
    if cfg.feedforward and model.nominal_d is None:
        raise ValueError("variant 'ra-smc-ff' needs the model's nominal_d")
    n = model.n_references
    Q, dQ = ca.MX.sym("Q_ref", 3, n), ca.MX.sym("dQ_ref", 3, n)
    q_k, dq_k = ca.MX.sym("q_k", 3), ca.MX.sym("dq_k", 3)
    x_d, r = ca.MX.sym("x_d", 2), ca.MX.sym("r")
    theta = ca.MX.sym("Theta", fuzzy_cfg.n_rules, 2)
    U = ca.MX.sym("U_ref", 2, n)
    h = law_head(model, cfg, fuzzy_cfg, (Q, dQ, q_k, dq_k), x_d, r)
    s = h.s
    if cfg.compensated:  # eq. 13 and eq. 21 in the C's order of operations
        dh, theta_next = fuzzy_compensation(theta, h.fis_input, s, T, cfg, fuzzy_cfg)
    else:
        dh, theta_next = ca.MX.zeros(2, 1), theta
    if cfg.feedforward:
        dh = dh + _nominal(model, h, U, r)
    if h.dx_e is not None:
        u = -ca.mtimes(h.ginv, dh + h.lam * h.dx_e + h.kappa * s + h.eta * h.sw)
    else:
        u = -ca.mtimes(h.ginv, dh + h.kappa * s + h.eta * h.sw)
    name, names_in = names
    return ca.Function(
        name, [Q, dQ, q_k, dq_k, x_d, theta, r, U], [u, s, dh, theta_next, h.x], names_in, OUT
    )


def _scalar_part(
    model: LawModel, T: float, cfg: LawGains, fuzzy_cfg: fuzzy.FuzzyConfig
) -> ca.Function:
    """Everything of :func:`law_function` but the sums over ``Theta`` and the input, as one SX
    Function of one follower: ``(Q_ref, dQ_ref, q_k, dq_k, x_d, r, U_ref) -> s, x, ginv[2 x
    2], terms[2 x 3], d_0, head, lt[K x 2]``: ``terms`` the columns ``lambda dx_e`` (order 2;
    zeros at order 1), ``kappa s``, ``eta sw(s)``; ``d_0`` the nominal ``d`` (ra-smc-ff, else
    zeros); ``head`` and ``last tg_q`` (``tg_q = T s_q / Gamma_q``) the factors of eq. 13
    and 21 (:func:`runtime.control.compensator.group_compensation`; zeros when not compensated). The
    same operations as the MX law (:func:`law_head`), in its order."""
    n = model.n_references
    Q, dQ = ca.SX.sym("Q_ref", 3, n), ca.SX.sym("dQ_ref", 3, n)
    q_k, dq_k = ca.SX.sym("q_k", 3), ca.SX.sym("dq_k", 3)
    x_d, r, U = ca.SX.sym("x_d", 2), ca.SX.sym("r"), ca.SX.sym("U_ref", 2, n)
    h = law_head(model, cfg, fuzzy_cfg, (Q, dQ, q_k, dq_k), x_d, r)
    s = h.s
    lam_term = ca.SX.zeros(2, 1) if h.dx_e is None else h.lam * h.dx_e
    K, H = fuzzy_cfg.n_levels, fuzzy_cfg.n_rules // fuzzy_cfg.n_levels
    head, last, lt = ca.SX.zeros(H, 1), ca.SX.zeros(K, 1), ca.SX.zeros(K, 2)
    if cfg.compensated:
        head, last = fuzzy.basis_parts_function(fuzzy_cfg)(h.fis_input)
        lt = ca.horzcat(*(last * (T * (s[q] / cfg.gamma[q])) for q in range(2)))
    d0 = _nominal(model, h, U, r) if cfg.feedforward else ca.SX.zeros(2, 1)
    terms = ca.horzcat(lam_term, h.kappa * s, h.eta * h.sw)
    return ca.Function(
        "law_scalars", [Q, dQ, q_k, dq_k, x_d, r, U], [s, h.x, h.ginv, terms, d0, head, last, lt],
        ["Q_ref", "dQ_ref", "q_k", "dq_k", "x_d", "r", "U_ref"],
        ["s", "x", "ginv", "terms", "d_0", "head", "last", "lt"],
    )  # fmt: skip


def group_law_function(
    model: LawModel, T: float, cfg: LawGains, fuzzy_cfg: fuzzy.FuzzyConfig, n: int
) -> ca.Function:
    """The controllers of ``n`` followers of one scheme and order in one Function, with the
    signature of ``law_function(...).map(n)`` and its very numbers: the scalar part of each
    follower (:func:`_scalar_part`) mapped, then the sums over every ``Theta`` column of the
    group at once (:func:`runtime.control.compensator.group_compensation`: a few vector operations
    of CasADi's virtual machine instead of a dozen per column), then ``u = -G^{-1} [d_hat +
    lambda dx_e + kappa s + eta sw(s)]`` (eq. 20; order 1 without the lambda term) as one
    block-diagonal product. The projection law keeps the mapped :func:`law_function`."""
    if cfg.feedforward and model.nominal_d is None:
        raise ValueError("variant 'ra-smc-ff' needs the model's nominal_d")
    if cfg.compensated and cfg.adaptation == "projection":
        return law_function(model, T, cfg, fuzzy_cfg).map(n)
    R, M = model.n_references, fuzzy_cfg.n_rules
    Q, dQ = ca.MX.sym("Q_ref", 3, R * n), ca.MX.sym("dQ_ref", 3, R * n)
    q_k, dq_k = ca.MX.sym("q_k", 3, n), ca.MX.sym("dq_k", 3, n)
    x_d, r = ca.MX.sym("x_d", 2, n), ca.MX.sym("r", 1, n)
    theta, U = ca.MX.sym("Theta", M, 2 * n), ca.MX.sym("U_ref", 2, R * n)
    parts = _scalar_part(model, T, cfg, fuzzy_cfg).map(n)(Q, dQ, q_k, dq_k, x_d, r, U)
    s, x, ginv, terms, d0, head, last, lt = parts
    dh: ca.MX | None = None
    theta_next = theta
    if cfg.compensated:
        dh, theta_next = group_compensation(theta, head, last, lt, cfg, T)
    if cfg.feedforward:
        dh = d0 if dh is None else dh + d0
    lam_term, kappa_term, eta_term = (terms[:, k::3] for k in range(3))
    # (((d_hat + lambda dx_e) + kappa s) + eta sw) as the law adds them (no d_hat: smc)
    v = [kappa_term, eta_term] if model.order == 1 else [lam_term, kappa_term, eta_term]
    acc = v[0] if dh is None else dh + v[0]
    for term in v[1:]:
        acc = acc + term
    blocks = ca.diagcat(*(ginv[:, 2 * f : 2 * f + 2] for f in range(n)))
    u = -ca.reshape(ca.mtimes(blocks, ca.vec(acc)), 2, n)
    if dh is None:
        dh = ca.MX.zeros(2, n)
    return ca.Function(
        f"group_step_{n}", [Q, dQ, q_k, dq_k, x_d, theta, r, U], [u, s, dh, theta_next, x], IN, OUT
    )


def follower_step_function(
    funcs: SchemeFunctions, T: float, cfg: LawGains, fuzzy_cfg: fuzzy.FuzzyConfig
) -> ca.Function:
    """One follower's controller step on the model ``funcs`` (any scheme and order), named
    ``follower_step``, with the common signature (module docstring); a variant the law
    does not define for the model's scheme and order is refused in one line."""
    return law_function(_law_model(funcs, cfg), T, cfg, fuzzy_cfg)


def _law_model(funcs: SchemeFunctions, cfg: LawGains) -> LawModel:
    """The :class:`LawModel` of ``funcs`` for ``cfg``'s variant; a variant the law does not
    define for the model's scheme and order is refused in one line."""
    if cfg.variant not in LAW_VARIANTS:
        raise ValueError(
            f"variant {cfg.variant!r} is not available for the {funcs.scheme} scheme of order "
            f"{funcs.order} (model {funcs.name!r}); choose from {', '.join(LAW_VARIANTS)}"
        )
    nominal = nominal_d_of(funcs) if cfg.feedforward else None
    return LawModel(funcs.scheme, funcs.order, funcs.relative_state, funcs.G_inv, nominal)


def group_step_function(
    funcs: SchemeFunctions, T: float, cfg: LawGains, fuzzy_cfg: fuzzy.FuzzyConfig, n: int
) -> ca.Function:
    """The controllers of ``n`` followers on the model ``funcs`` in one Function: the numbers
    of :func:`follower_step_function` mapped over them (:func:`group_law_function`); a
    variant the law does not define is refused as there."""
    return group_law_function(_law_model(funcs, cfg), T, cfg, fuzzy_cfg, n)

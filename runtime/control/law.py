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
from typing import Protocol

import casadi as ca

from runtime.base.angles import Symbolic, wrap_angle_mx
from runtime.control import fuzzy
from runtime.control.compensator import AdaptationGains, fuzzy_compensation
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
    args = pose_args(model, Q, dQ, q_k, dq_k)
    rel = model.relative_state(*args, r)
    ginv = model.G_inv(*args, r)
    ginv = ginv[0] if isinstance(ginv, list | tuple) else ginv
    lpsi = model.scheme == "l-psi"
    err2 = wrap_angle_mx(rel[1] - x_d[1]) if lpsi else rel[1] - x_d[1]
    x_e = ca.vertcat(rel[0] - x_d[0], err2)
    a2 = fuzzy.fis_psi(rel[1], x_d[1], fuzzy_cfg) if lpsi else rel[1]
    lam, kappa, eta = (ca.DM(list(v)) for v in (cfg.lam, cfg.kappa, cfg.eta))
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
    if cfg.compensated:  # eq. 13 and eq. 21 in the C's order of operations
        dh, theta_next = fuzzy_compensation(theta, fis_input, s, T, cfg, fuzzy_cfg)
    else:
        dh, theta_next = ca.MX.zeros(2, 1), theta
    if cfg.feedforward:
        assert model.nominal_d is not None
        d0 = model.nominal_d(*args, *(U[:, m] for m in range(n)), r)
        dh = dh + (d0[0] if isinstance(d0, list | tuple) else d0)
    if model.order == 2:
        u = -ca.mtimes(ginv, dh + lam * dx_e + kappa * s + eta * sw)
    else:
        u = -ca.mtimes(ginv, dh + kappa * s + eta * sw)
    x = ca.vertcat(rel[0], rel[1])
    name, names_in = names
    return ca.Function(
        name, [Q, dQ, q_k, dq_k, x_d, theta, r, U], [u, s, dh, theta_next, x], names_in, OUT
    )


def follower_step_function(
    funcs: SchemeFunctions, T: float, cfg: LawGains, fuzzy_cfg: fuzzy.FuzzyConfig
) -> ca.Function:
    """One follower's controller step on the model ``funcs`` (any scheme and order), named
    ``follower_step``, with the common signature (module docstring); a variant the law
    does not define for the model's scheme and order is refused in one line."""
    if cfg.variant not in LAW_VARIANTS:
        raise ValueError(
            f"variant {cfg.variant!r} is not available for the {funcs.scheme} scheme of order "
            f"{funcs.order} (model {funcs.name!r}); choose from {', '.join(LAW_VARIANTS)}"
        )
    nominal = nominal_d_of(funcs) if cfg.feedforward else None
    model = LawModel(funcs.scheme, funcs.order, funcs.relative_state, funcs.G_inv, nominal)
    return law_function(model, T, cfg, fuzzy_cfg)

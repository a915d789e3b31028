"""The follower's controller for the l-l scheme and for first-order models (CasADi).

Second order (accelerations in, eq. 3), l-l scheme: the paper's law of eq. 16-21
applied unchanged to the outputs ``x = [l_ik, l_jk]`` (:mod:`runtime.ll_scheme`), with
the l-l model's relative state and G^{-1}:

- ``x_e = x - x^d`` (both entries distances, no wrapping), ``s = dx_e + lambda x_e``
  (eq. 16), ``u = -G^{-1} [d_hat + lambda dx_e + kappa s + eta sw(s)]`` (eq. 19-20,
  constant ``x^d``), ``d_hat = Theta^T xi(a)`` with ``a = [l_ik, l_jk, dl_ik, dl_jk]``
  (eq. 13) and the adaptive law of eq. 21 on ``s``.

First order (velocities in, eq. 1; docs/kinematic.md), either scheme:

- ``dx = G u_k + d`` (the model's eq. 7 of order 1, ``d`` its uncertainty), sliding
  variable ``s = x_e`` (the ``psi`` entry wrapped to ``(-pi, pi]`` for l-psi),
  ``u = G^{-1} (dx^d - d_hat - kappa s - eta sw(s))`` with ``dx^d = 0``, the adaptive
  law of eq. 21 on this ``s``, and FIS inputs ``a = [x_1, x_2, s_1, s_2]`` (the relative
  state and the sliding variable: rates are not measured at order 1; for l-psi the psi
  entry as :func:`runtime.fuzzy.fis_psi` gives it, as for the paper's law).

``sw`` is ``sign`` (``ra-smc``, ``smc``, ``ra-smc-ff``) or ``sat(s / phi_b)``
(``ra-smc-sat``); ``smc`` has ``d_hat = 0`` and no adaptation, as in
:mod:`runtime.sliding_mode`; ``ra-smc-ff`` adds the nominal ``d_0`` (the model's ``d`` at
``Delta = 0``, ``pi = 0``: ``sum_m L_m u_m + F``, ``F = 0`` at order 1;
:func:`scheme_nominal_d_function`) to the FIS output. ``d_hat`` and ``Theta_{n+1}`` come
from :func:`runtime.compensator.fuzzy_compensation`, in the order of operations of the
exported C.

Every controller here has one signature, whatever the scheme and order:
``(Q_ref[3 x n], dQ_ref[3 x n], q_k, dq_k, x_d, Theta, r, U_ref[2 x n]) -> u, s, d_hat,
Theta_next, x``, ``n`` the reference robots (1 or 2), the rates ignored at order 1,
``U_ref`` the reference robots' inputs as the follower received them (``ra-smc-ff``
only).
"""

from __future__ import annotations

import casadi as ca

from runtime import fuzzy
from runtime.base.angles import Symbolic, wrap_angle_mx
from runtime.compensator import fuzzy_compensation
from runtime.model_functions import SchemeFunctions
from runtime.sliding_mode import ControllerConfig, controller_step_function, nominal_d_function

#: The variants these laws implement (the names of :mod:`runtime.sliding_mode`).
SCHEME_VARIANTS: tuple[str, ...] = ("ra-smc", "smc", "ra-smc-sat", "ra-smc-ff")
_IN = ["Q_ref", "dQ_ref", "q_k", "dq_k", "x_d", "Theta", "r", "U_ref"]
_OUT = ["u", "s", "d_hat", "Theta_next", "x"]


def pose_args(
    funcs: SchemeFunctions, Q: Symbolic, dQ: Symbolic, q_k: Symbolic, dq_k: Symbolic
) -> list:
    """The generated functions' leading arguments: per reference robot its pose and (order
    2) rates, then the follower's."""
    args: list = []
    for m in range(funcs.n_references):
        args += [Q[:, m], dQ[:, m]] if funcs.order == 2 else [Q[:, m]]
    return args + ([q_k, dq_k] if funcs.order == 2 else [q_k])


def scheme_nominal_d_function(funcs: SchemeFunctions) -> ca.Function:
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


def follower_step_function(
    funcs: SchemeFunctions,
    T: float,
    cfg: ControllerConfig,
    fuzzy_cfg: fuzzy.FuzzyConfig,
) -> ca.Function:
    """One follower's controller step for ``funcs``'s scheme and order (module docstring),
    named ``follower_step``; the paper's l-psi order-2 law is
    :func:`runtime.sliding_mode.controller_step_function` behind the common signature."""
    n = funcs.n_references
    Q, dQ = ca.MX.sym("Q_ref", 3, n), ca.MX.sym("dQ_ref", 3, n)
    q_k, dq_k = ca.MX.sym("q_k", 3), ca.MX.sym("dq_k", 3)
    x_d, r = ca.MX.sym("x_d", 2), ca.MX.sym("r")
    theta = ca.MX.sym("Theta", fuzzy_cfg.n_rules, 2)
    U = ca.MX.sym("U_ref", 2, n)
    ins = [Q, dQ, q_k, dq_k, x_d, theta, r, U]
    if funcs.scheme == "l-psi" and funcs.order == 2:
        nominal = nominal_d_function(funcs.uncertainty_d) if cfg.feedforward else None
        ctrl = controller_step_function(
            funcs.relative_state, funcs.G_inv, T, cfg, fuzzy_cfg, nominal_d=nominal
        )
        outs = list(ctrl(Q[:, 0], dQ[:, 0], q_k, dq_k, x_d, theta, r, U[:, 0]))
        return ca.Function("follower_step", ins, outs, _IN, _OUT)
    if cfg.variant not in SCHEME_VARIANTS:
        raise ValueError(
            f"variant {cfg.variant!r} is not available for the {funcs.scheme} scheme of order "
            f"{funcs.order} (model {funcs.name!r}); choose from {', '.join(SCHEME_VARIANTS)}"
        )
    args = pose_args(funcs, Q, dQ, q_k, dq_k)
    rel = funcs.relative_state(*args, r)
    ginv = funcs.G_inv(*args, r)
    ginv = ginv[0] if isinstance(ginv, list | tuple) else ginv
    x = ca.vertcat(rel[0], rel[1])
    err2 = wrap_angle_mx(rel[1] - x_d[1]) if funcs.scheme == "l-psi" else rel[1] - x_d[1]
    x_e = ca.vertcat(rel[0] - x_d[0], err2)
    lam, kappa, eta = (ca.DM(list(v)) for v in (cfg.lam, cfg.kappa, cfg.eta))
    if funcs.order == 2:
        dx_e = ca.vertcat(rel[2], rel[3])
        s = dx_e + lam * x_e
        fis_input = ca.vertcat(rel[0], rel[1], rel[2], rel[3])
    else:
        s = x_e
        a2 = fuzzy.fis_psi(rel[1], x_d[1], fuzzy_cfg) if funcs.scheme == "l-psi" else rel[1]
        fis_input = ca.vertcat(rel[0], a2, s[0], s[1])
    if cfg.saturated:
        sw = ca.fmin(ca.fmax(s / cfg.boundary, -1.0), 1.0)
    else:
        sw = ca.sign(s)
    if cfg.compensated:
        dh, theta_next = fuzzy_compensation(theta, fis_input, s, T, cfg, fuzzy_cfg)
    else:
        dh, theta_next = ca.MX.zeros(2, 1), theta
    if cfg.feedforward:
        us = [U[:, m] for m in range(n)]
        d0 = scheme_nominal_d_function(funcs)(*pose_args(funcs, Q, dQ, q_k, dq_k), *us, r)
        dh = dh + (d0[0] if isinstance(d0, list | tuple) else d0)
    if funcs.order == 2:
        u = -ca.mtimes(ginv, dh + lam * dx_e + kappa * s + eta * sw)
    else:
        u = -ca.mtimes(ginv, dh + kappa * s + eta * sw)
    return ca.Function("follower_step", ins, [u, s, dh, theta_next, x], _IN, _OUT)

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
  state and the sliding variable: rates are not measured at order 1).

``sw`` is ``sign`` (``ra-smc``, ``smc``) or ``sat(s / phi_b)`` (``ra-smc-sat``); ``smc``
has ``d_hat = 0`` and no adaptation, as in :mod:`runtime.sliding_mode`. ``d_hat`` and
``Theta_{n+1}`` come from :func:`runtime.compensator.fuzzy_compensation`, in the order of
operations of the exported C.

Every controller here has one signature, whatever the scheme and order:
``(Q_ref[3 x n], dQ_ref[3 x n], q_k, dq_k, x_d, Theta, r) -> u, s, d_hat, Theta_next, x``,
``n`` the reference robots (1 or 2), the rates ignored at order 1.
"""

from __future__ import annotations

import casadi as ca

from runtime import fuzzy
from runtime.base.angles import wrap_angle_mx
from runtime.compensator import fuzzy_compensation
from runtime.scheme_models import SchemeFunctions
from runtime.sliding_mode import ControllerConfig, controller_step_function

#: The variants these laws implement (the names of :mod:`runtime.sliding_mode`).
SCHEME_VARIANTS: tuple[str, ...] = ("ra-smc", "smc", "ra-smc-sat")
_IN = ["Q_ref", "dQ_ref", "q_k", "dq_k", "x_d", "Theta", "r"]
_OUT = ["u", "s", "d_hat", "Theta_next", "x"]


def pose_args(funcs: SchemeFunctions, Q: ca.MX, dQ: ca.MX, q_k: ca.MX, dq_k: ca.MX) -> list:
    """The generated functions' leading arguments: per reference robot its pose and (order
    2) rates, then the follower's."""
    args: list = []
    for m in range(funcs.n_references):
        args += [Q[:, m], dQ[:, m]] if funcs.order == 2 else [Q[:, m]]
    return args + ([q_k, dq_k] if funcs.order == 2 else [q_k])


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
    if funcs.scheme == "l-psi" and funcs.order == 2:
        ctrl = controller_step_function(funcs.relative_state, funcs.G_inv, T, cfg, fuzzy_cfg)
        outs = list(ctrl(Q[:, 0], dQ[:, 0], q_k, dq_k, x_d, theta, r))
        return ca.Function("follower_step", [Q, dQ, q_k, dq_k, x_d, theta, r], outs, _IN, _OUT)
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
        fis_input = ca.vertcat(rel[0], rel[1], s[0], s[1])
    if cfg.saturated:
        sw = ca.fmin(ca.fmax(s / cfg.boundary, -1.0), 1.0)
    else:
        sw = ca.sign(s)
    if cfg.compensated:
        dh, theta_next = fuzzy_compensation(theta, fis_input, s, T, cfg, fuzzy_cfg)
    else:
        dh, theta_next = ca.MX.zeros(2, 1), theta
    if funcs.order == 2:
        u = -ca.mtimes(ginv, dh + lam * dx_e + kappa * s + eta * sw)
    else:
        u = -ca.mtimes(ginv, dh + kappa * s + eta * sw)
    return ca.Function(
        "follower_step", [Q, dQ, q_k, dq_k, x_d, theta, r], [u, s, dh, theta_next, x], _IN, _OUT
    )

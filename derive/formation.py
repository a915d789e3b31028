"""The formation dynamics, derived: eq. (7)-(8) from eq. (1)-(6).

Glossary: ``T`` the outputs (``[l_ik, psi_ik]`` or ``[l_ik, l_jk]``), ``G``
the follower's input matrix, ``L`` the leaders' input matrices (one per
reference robot), ``F`` the drift, ``P`` the disturbance term, so that
(eq. 7)

    T^(order) = G (I + Delta_k) u_k + sum_m L_m (I + Delta_m) u_m + F + P.

The outputs are differentiated ``order`` times along the robots' motion
(chain rule over the poses and rates), the robot model of eq. (3) (or eq. (1)
for order 1) is substituted, and G, L, F, P are read off by coefficient
matching. :func:`derive` then proves the residual of eq. (7) is identically
zero; nothing about the structure is assumed that is not checked.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.identity import CanonicalForm
from derive.model_file import ModelSpec
from derive.outputs import OutputMap, l_l, l_psi
from derive.robot import Robot, castor_offset, make_robot, robot_radius


@dataclass(frozen=True)
class FormationModel:
    """The derived formation model of one model file."""

    spec: ModelSpec
    r: sp.Symbol  # robot radius
    d: sp.Expr  # castor offset (r, or a number)
    follower: Robot  # robot k
    leaders: tuple[Robot, ...]  # (i,) for l-psi, (i, j) for l-l
    outputs: OutputMap  # T(q)
    rate: sp.Matrix  # dT/dt as a function of poses and rates
    accel: sp.Matrix  # T^(order) with the robot model substituted
    G: sp.Matrix
    L: tuple[sp.Matrix, ...]
    F: sp.Matrix
    P: sp.Matrix
    residual_zero: bool

    @property
    def robots(self) -> tuple[Robot, ...]:
        return (*self.leaders, self.follower)

    def d_term(self) -> sp.Matrix:
        """The lumped uncertainty of eq. (8): ``d = G Delta_k u_k + sum L (I+Delta) u + F + P``."""
        k = self.follower
        d = self.G * sp.diag(*k.Delta) * k.u + self.F + self.P
        for Lm, m in zip(self.L, self.leaders, strict=True):
            d += Lm * m.effective_input()
        return d


def time_derivative(expr: sp.Matrix, robots: tuple[Robot, ...], order: int) -> sp.Matrix:
    """``d/dt expr(q, dq)`` by the chain rule, with the model's highest derivative substituted.

    Order 1: ``expr`` depends on the poses only and ``dq`` is replaced by eq. (1).
    Order 2: called on ``dT/dt`` (poses and rates) with ``ddq`` replaced by eq. (3).
    """
    out = sp.zeros(expr.rows, 1)
    for n in robots:
        if order == 2:
            out += expr.jacobian(n.q) * n.dq + expr.jacobian(n.dq) * n.highest_derivative(2)
        else:
            out += expr.jacobian(n.q) * n.highest_derivative(1)
    return out


def rate_of(expr: sp.Matrix, robots: tuple[Robot, ...]) -> sp.Matrix:
    """``dT/dt = sum_n (dT/dq_n) dq_n``: the output rates in poses and rates."""
    out = sp.zeros(expr.rows, 1)
    for n in robots:
        out += expr.jacobian(n.q) * n.dq
    return out


def _zero_at(expr: sp.Matrix, symbols: list[sp.Symbol]) -> sp.Matrix:
    return expr.xreplace({s: sp.S.Zero for s in symbols})


def derive(spec: ModelSpec) -> FormationModel:
    """Derive G, L, F, P of eq. (7) for the model file's assumptions and prove the identity."""
    r = robot_radius()
    d = castor_offset(spec, r)
    k = make_robot("k", spec)
    if spec.scheme == "l-psi":
        leaders: tuple[Robot, ...] = (make_robot("i", spec),)
        outputs = l_psi(leaders[0], k, d)
    else:
        leaders = (make_robot("i", spec), make_robot("j", spec))
        outputs = l_l(leaders[0], leaders[1], k, d)
    robots = (*leaders, k)
    rate = rate_of(outputs.exprs, robots)
    accel = time_derivative(rate if spec.order == 2 else outputs.exprs, robots, spec.order)

    inputs = [s for n in robots for s in n.u]
    deltas = [s for n in robots for s in n.delta_symbols]
    pis = [s for n in robots for s in n.pi_symbols]
    nominal = _zero_at(accel, deltas)  # Delta = 0: what multiplies u is G (resp. L)
    G = nominal.jacobian(k.u).applyfunc(_expand_top)
    L = tuple(nominal.jacobian(m.u).applyfunc(_expand_top) for m in leaders)
    unforced = _zero_at(accel, inputs)
    F = _zero_at(unforced, pis).applyfunc(_expand_top)
    # accel is linear in pi: read P off its Jacobian, so no cancelling rate terms remain.
    P = (unforced.jacobian(pis) * sp.Matrix(pis)).applyfunc(_expand_top)

    model = FormationModel(
        spec=spec,
        r=r,
        d=d,
        follower=k,
        leaders=leaders,
        outputs=outputs,
        rate=rate,
        accel=accel,
        G=G,
        L=L,
        F=F,
        P=P,
        residual_zero=False,
    )
    residual = accel - (G * k.effective_input() + F + P)
    for Lm, m in zip(L, leaders, strict=True):
        residual -= Lm * m.effective_input()
    canon = CanonicalForm(k, leaders, d)
    zero = all(canon.is_zero(e) for e in residual)
    return FormationModel(**{**model.__dict__, "residual_zero": zero})


def _expand_top(expr: sp.Expr) -> sp.Expr:
    """Distribute products over sums without expanding inside roots and functions.

    Keeps ``sqrt(e_x**2 + e_y**2)`` as one shared subexpression, so the terms
    stay small and the code generator's common-subexpression pass finds them.
    """
    return sp.expand(expr, deep=False)

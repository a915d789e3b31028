"""The generated functions of a model (the API of ``generated/<model>/``), as SymPy specs.

Each :class:`~derive.function_spec.FunctionSpec` names its inputs and outputs;
:mod:`derive.codegen` turns them into CasADi Functions and C. For the l-psi
scheme of order 2 (the paper):

- ``relative_state(q_i, dq_i, q_k, dq_k, r) -> l, psi, dl, dpsi, phi`` (eq. 4-6)
- ``formation_terms(q_i, dq_i, q_k, dq_k, pi_i, pi_k, r) -> G, L, F, P`` (eq. 7)
- ``G_inv(q_i, dq_i, q_k, dq_k, r) -> G_inv`` (Remark 4, closed form)
- ``formation_accel(q_i, dq_i, q_k, dq_k, u_i, u_k, Delta_i, Delta_k, pi_i, pi_k, r)
  -> accel`` (eq. 7) and ``uncertainty_d(...) -> d`` (eq. 8)
- ``robot_dynamics(q, dq, u, Delta, pi) -> qdot, ddq`` (eq. 3; ``qdot = dq``)

The l-l scheme has the same functions with the second reference robot ``j``
(``q_j, dq_j, u_j, Delta_j, pi_j``) after ``i``. Order 1 models drop the rates
from the state (``dq`` is eq. (1)'s output) and name the rate function
``formation_rate``; their plant is ``robot_kinematics(q, u, Delta, pi) -> qdot``.
"""

from __future__ import annotations

import sympy as sp

from derive.formation import FormationModel
from derive.function_spec import Arg, FunctionSpec, Output
from derive.model_file import ModelSpec
from derive.remark4 import Remark4
from derive.robot import Robot, make_robot
from runtime.base.errors import FormationError

Q_DOC = "pose [x (m), y (m), theta (rad)]"
DQ_DOC = "rates [dx/dt (m/s), dy/dt (m/s), dtheta/dt (rad/s)]"
U2_DOC = "inputs [alpha (m/s^2), beta (rad/s^2)] of eq. (3)"
U1_DOC = "inputs [v (m/s), w (rad/s)] of eq. (1)"
DELTA_DOC = "parameter variation [eps, eps'], the diagonal of Delta_n in eq. (3) (-)"
PI_DOC = "disturbance [pi_x, pi_y, pi_theta] of eq. (3) (m/s^2, m/s^2, rad/s^2)"
R_DOC = "robot radius r (m); the castor offset is r unless the model file fixes it"


class SingularModelError(FormationError):
    """The model's G is singular everywhere: no controller of the form (20) exists."""


def _robot_args(n: Robot, order: int, role: str) -> tuple[Arg, ...]:
    args = [Arg(f"q_{n.label}", tuple(n.q), f"{role}: {Q_DOC}")]
    if order == 2:
        args.append(Arg(f"dq_{n.label}", tuple(n.dq), f"{role}: {DQ_DOC}"))
    return tuple(args)


def _role(model: FormationModel, n: Robot) -> str:
    return "follower k" if n is model.follower else f"reference robot {n.label}"


def _geometry(model: FormationModel) -> list[Output]:
    """The relative state: wrapped angles and rates of the outputs."""
    k = model.follower
    outs: list[Output] = []
    if model.spec.scheme == "l-psi":
        i = model.leaders[0]
        ex = i.q[0] - k.q[0] - model.d * sp.cos(k.theta)
        ey = i.q[1] - k.q[1] - model.d * sp.sin(k.theta)
        ci, si, ck, sk = sp.cos(i.theta), sp.sin(i.theta), sp.cos(k.theta), sp.sin(k.theta)
        # psi = pi + zeta - theta_i (5): cos psi ~ -(e . heading_i), sin psi ~ -(heading_i x e)
        psi = sp.atan2(-(ey * ci - ex * si), -(ex * ci + ey * si))
        phi = sp.atan2(-(ey * ck - ex * sk), -(ex * ck + ey * sk))
        outs.append(Output("l", sp.Matrix([model.outputs.exprs[0]]), "l_ik of eq. (4) (m)"))
        outs.append(
            Output("psi", sp.Matrix([psi]), "psi_ik of eq. (5)-(6), in (-pi, pi] (rad)", angle=True)
        )
        if model.spec.order == 2:
            outs.append(Output("dl", sp.Matrix([model.rate[0]]), "dl_ik/dt (m/s)"))
            outs.append(Output("dpsi", sp.Matrix([model.rate[1]]), "dpsi_ik/dt (rad/s)"))
        outs.append(
            Output(
                "phi",
                sp.Matrix([phi]),
                "phi_ik = psi_ik + theta_i - theta_k, in (-pi, pi]",
                angle=True,
            )
        )
        return outs
    for row, m in enumerate(model.leaders):
        name = f"l_{m.label}k"
        outs.append(Output(name, sp.Matrix([model.outputs.exprs[row]]), f"{name} (m)"))
    if model.spec.order == 2:
        for row, m in enumerate(model.leaders):
            name = f"dl_{m.label}k"
            outs.append(Output(name, sp.Matrix([model.rate[row]]), f"d{name[1:]}/dt (m/s)"))
    return outs


def function_specs(model: FormationModel, remark4: Remark4) -> list[FunctionSpec]:
    """The functions to generate for a derived model (sorted by name)."""
    spec = model.spec
    if remark4.singular_everywhere:
        raise SingularModelError(
            f"model {spec.name!r} ({spec.source}): G is singular for every state "
            f"(det G = 0, castor offset {spec.castor_offset}); see Remark 4"
        )
    order = spec.order
    robots = model.robots
    state_args: list[Arg] = []
    for n in robots:
        state_args += _robot_args(n, order, _role(model, n))
    r_arg = Arg("r", (model.r,), R_DOC)
    pi_args = [Arg(f"pi_{n.label}", n.pi_symbols, f"{_role(model, n)}: {PI_DOC}") for n in robots]
    u_doc = U2_DOC if order == 2 else U1_DOC
    u_args = [Arg(f"u_{n.label}", tuple(n.u), f"{_role(model, n)}: {u_doc}") for n in robots]
    delta_args = [
        Arg(f"Delta_{n.label}", n.delta_symbols, f"{_role(model, n)}: {DELTA_DOC}") for n in robots
    ]
    full_args = (*state_args, *u_args, *delta_args, *pi_args, r_arg)
    eq_T = "eq. (4)-(6)" if spec.scheme == "l-psi" else "the l-l distances"

    terms = [Output("G", model.G, "follower input matrix G_ik of eq. (7)")]
    for Lm, m in zip(model.L, model.leaders, strict=True):
        name = "L" if len(model.L) == 1 else f"L_{m.label}"
        terms.append(Output(name, Lm, f"input matrix of reference robot {m.label}, eq. (7)"))
    if order == 2:
        terms.append(Output("F", model.F, "drift F_ik of eq. (7)"))
    terms.append(Output("P", model.P, "disturbance term P_ik of eq. (7)"))

    rate_name = "formation_accel" if order == 2 else "formation_rate"
    specs = [
        FunctionSpec(
            "relative_state",
            (*state_args, r_arg),
            tuple(_geometry(model)),
            f"The formation outputs of {eq_T} and their rates, from the robots' states.",
        ),
        FunctionSpec(
            "formation_terms",
            (*state_args, *pi_args, r_arg),
            tuple(terms),
            "The terms of eq. (7): T'' = G (I + Delta_k) u_k + L (I + Delta_i) u_i + F + P.",
        ),
        FunctionSpec(
            "G_inv",
            (*state_args, r_arg),
            (Output("G_inv", remark4.G_inv, "inverse of G in closed form (Remark 4)"),),
            "G^{-1} = adj(G) / det(G) with det(G) in closed form (Remark 4); used by eq. (20).",
        ),
        FunctionSpec(
            rate_name,
            full_args,
            (
                Output(
                    "accel" if order == 2 else "rate",
                    model.accel,
                    "the left side of eq. (7): the outputs' highest derivative",
                ),
            ),
            "Eq. (7) evaluated: the formation outputs' acceleration (order 2) or rate (order 1).",
        ),
        FunctionSpec(
            "uncertainty_d",
            full_args,
            (Output("d", model.d_term(), "the lumped uncertainty d_ik of eq. (8)"),),
            "d_ik of eq. (8): G Delta_k u_k + L (I + Delta_i) u_i + F + P.",
        ),
        _plant_spec(spec),
    ]
    for s in specs:
        s.free_symbol_check()
    return sorted(specs, key=lambda s: s.name)


def _plant_spec(spec: ModelSpec) -> FunctionSpec:
    n = make_robot("n", spec)
    q = Arg("q", tuple(n.q), Q_DOC)
    u_doc = U2_DOC if spec.order == 2 else U1_DOC
    u = Arg("u", tuple(n.u), u_doc)
    delta = Arg("Delta", n.delta_symbols, DELTA_DOC)
    pi = Arg("pi", n.pi_symbols, PI_DOC)
    if spec.order == 2:
        dq = Arg("dq", tuple(n.dq), DQ_DOC)
        return FunctionSpec(
            "robot_dynamics",
            (q, dq, u, delta, pi),
            (
                Output("qdot", n.dq, "the pose rates dq/dt, equal to the input dq"),
                Output("ddq", n.highest_derivative(2), "the accelerations of eq. (3)"),
            ),
            "One robot's dynamics, eq. (3): the time derivative of the state [q, dq].",
        )
    return FunctionSpec(
        "robot_kinematics",
        (q, u, delta, pi),
        (Output("qdot", n.highest_derivative(1), "the rates of eq. (1) with uncertainty"),),
        "One robot's kinematics, eq. (1), with parameter variation and disturbance.",
    )

"""One controller period of the whole team as a CasADi Function, and chunks of them.

Per period ``T`` (eq. 16-21 per follower, then eq. 3 for every robot):

1. the leader's input from its tracker (:mod:`runtime.leader`);
2. every follower's relative state, sliding surface, fuzzy estimate ``d_hat``,
   input ``u_k`` (eq. 20) with ``Theta_n``, and ``Theta_{n+1}`` (eq. 21) — one
   mapped call of :func:`runtime.sliding_mode.controller_step_function`;
3. the true ``d`` of eq. (8) for the log (generated ``uncertainty_d`` with the
   true Delta and pi);
4. the plant over ``T`` with the inputs held (:mod:`runtime.plant`), and the
   leader's reference unicycle;
5. for the log, ``||Theta_q||`` of every column of ``Theta_{n+1}``
   (:func:`theta_norm_function`).

:func:`chunk_function` unrolls ``K`` periods into one Function, so Python is
entered once per ``K`` periods; the intermediate ``Theta`` stay inside CasADi.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from runtime.leader import leader_control_function, reference_step_function
from runtime.log import LOG_NAMES
from runtime.model_functions import ModelFunctions
from runtime.plant import disturbance_mx, team_rk4_function
from runtime.scenario import Scenario
from runtime.sliding_mode import ControllerConfig, controller_step_function, nominal_d_function


@dataclass(frozen=True)
class TeamLayout:
    """Sizes of a scenario's team: N robots (leader first), F followers, M fuzzy rules."""

    n_robots: int
    n_followers: int
    n_rules: int
    leader_index: tuple[int, ...]


def team_layout(scenario: Scenario) -> TeamLayout:
    """The team's sizes and each follower's leader (robot index)."""
    return TeamLayout(
        n_robots=len(scenario.robot_ids),
        n_followers=len(scenario.followers),
        n_rules=scenario.fuzzy.n_rules,
        leader_index=tuple(int(j) for j in scenario.leader_indices()),
    )


def team_plant_function(
    scenario: Scenario,
    funcs: ModelFunctions,
    delta: np.ndarray,
) -> ca.Function:
    """Everything of a period but the followers' controllers:
    ``team_plant(t, X[6 x N], ref[3], u_f[2 x F]) -> X_next, ref_next, u_leader[2], d[2F]``.

    The leader's input from its tracker, the true ``d`` of eq. (8) of every
    follower (for the log) and RK4 of eq. (3) for the whole team with the inputs
    held. The Python backend calls it after the mapped controller step; the C
    backend calls its CasADi C after ``fsmc_step`` of every follower.
    """
    lay = team_layout(scenario)
    N, F = lay.n_robots, lay.n_followers
    T = scenario.controller_period
    lidx = list(lay.leader_index)
    specs = scenario.disturbances()
    d_map = funcs.uncertainty_d.map(F)
    lead = leader_control_function(scenario.leader.reference, scenario.leader_controller)
    ref_step = reference_step_function(scenario.leader.reference, T)
    plant = team_rk4_function(
        funcs.robot_dynamics, specs, delta, scenario.dt, scenario.controller_every
    )
    t, X = ca.MX.sym("t"), ca.MX.sym("X", 6, N)
    ref, u_f = ca.MX.sym("ref", 3), ca.MX.sym("u_f", 2, F)
    r = scenario.radius
    q, dq = X[0:3, :], X[3:6, :]
    q_i, dq_i = q[:, lidx], dq[:, lidx]
    u_lead = lead(t, q[:, 0], dq[:, 0], ref)
    U = ca.horzcat(u_lead, u_f)
    Delta = ca.DM(np.asarray(delta, dtype=float).T)
    pi_t = disturbance_mx(t, specs)
    d = d_map(
        q_i,
        dq_i,
        q[:, 1:],
        dq[:, 1:],
        U[:, lidx],
        u_f,
        Delta[:, lidx],
        Delta[:, 1:],
        pi_t[:, lidx],
        pi_t[:, 1:],
        r,
    )
    outputs = [ca.densify(o) for o in (plant(t, X, U), ref_step(t, ref), u_lead, ca.vec(d))]
    # MX with mapped calls, not expanded: the C of a 1000-robot team stays small
    return ca.Function(
        "team_plant",
        [t, X, ref, u_f],
        outputs,
        ["t", "X", "ref", "u_f"],
        ["X_next", "ref_next", "u_leader", "d"],
    )


def theta_norm_function(n_rules: int) -> ca.Function:
    """``theta_norm(theta[M]) -> sqrt(theta_0^2 + theta_1^2 + ... + theta_{M-1}^2)``: the
    Euclidean norm of one column of Theta (eq. 13), the squares added in rule order
    (as the C backend's loop adds them, so both give the same bits)."""
    col = ca.SX.sym("theta", n_rules)
    acc = col[0] * col[0]
    for i in range(1, n_rules):
        acc = acc + col[i] * col[i]
    return ca.Function("theta_norm", [col], [ca.sqrt(acc)], ["theta"], ["norm"])


def team_step_function(
    scenario: Scenario,
    cfg: ControllerConfig,
    funcs: ModelFunctions,
    delta: np.ndarray,
) -> ca.Function:
    """``team_step(t, X[6 x N], ref[3], Theta[M x 2F]) -> X_next, ref_next, Theta_next, logs``.

    The mapped controller step of every follower, then :func:`team_plant_function`.
    The logs (``l, psi [F]``, ``s, u, d, d_hat [2F]``, ``theta_norm [2F]``: the norm of
    each column of ``Theta_next``, ``u_leader [2]``, ``X [6N]``)
    are columns, follower-major (entry ``2f + j`` is component ``j`` of follower ``f``),
    taken at the start of the period.
    """
    lay = team_layout(scenario)
    N, F, M = lay.n_robots, lay.n_followers, lay.n_rules
    T = scenario.controller_period
    lidx = list(lay.leader_index)
    nominal = nominal_d_function(funcs.uncertainty_d)
    ctrl = controller_step_function(
        funcs.relative_state, funcs.G_inv, T, cfg, scenario.fuzzy, nominal_d=nominal
    )
    ctrl_map = ctrl.map(F)
    plant = team_plant_function(scenario, funcs, delta)

    t, X = ca.MX.sym("t"), ca.MX.sym("X", 6, N)
    ref, Theta = ca.MX.sym("ref", 3), ca.MX.sym("Theta", M, 2 * F)
    q, dq = X[0:3, :], X[3:6, :]
    x_d = ca.DM(scenario.desired().T)  # 2 x F
    u_f, s, d_hat, theta_next, x_rel = ctrl_map(
        q[:, lidx],
        dq[:, lidx],
        q[:, 1:],
        dq[:, 1:],
        x_d,
        Theta,
        scenario.radius,
        ca.DM.zeros(2, F),  # u_i, the leader's input as received: zero until the link carries it
    )
    x_next, ref_next, u_lead, d = plant(t, X, ref, u_f)
    theta_norm = theta_norm_function(M).map(2 * F)(theta_next)
    outputs = [
        ca.densify(o)  # dense, so every entry is written (smc's d_hat is 0)
        for o in (
            x_next,
            ref_next,
            theta_next,
            x_rel[0, :].T,
            x_rel[1, :].T,
            ca.vec(s),
            ca.vec(u_f),
            d,
            ca.vec(d_hat),
            ca.vec(theta_norm),
            u_lead,
            ca.vec(X),
        )
    ]
    names_out = ["X_next", "ref_next", "Theta_next", *LOG_NAMES]
    return ca.Function(
        "team_step", [t, X, ref, Theta], outputs, ["t", "X", "ref", "Theta"], names_out
    )


def chunk_function(step: ca.Function, K: int, T: float) -> ca.Function:
    """``K`` periods of ``step`` unrolled: ``(n0, X, ref, Theta) -> X_K, ref_K, Theta_K, logs``.

    ``n0`` is the index of the chunk's first period; period ``n`` starts at
    ``t = n * T`` (the product, rounded once, exactly as the C backend computes it).
    Each log output is the step's log column for period ``k`` in column ``k``.
    """
    n0 = ca.MX.sym("n0")
    X = ca.MX.sym("X", step.size_in(1))
    ref = ca.MX.sym("ref", step.size_in(2))
    Theta = ca.MX.sym("Theta", step.size_in(3))
    x, rf, th = X, ref, Theta
    n_logs = step.n_out() - 3
    logs: list[list[ca.MX]] = [[] for _ in range(n_logs)]
    for k in range(K):
        out = step((n0 + k) * T, x, rf, th)
        x, rf, th = out[0], out[1], out[2]
        for j in range(n_logs):
            logs[j].append(out[3 + j])
    return ca.Function(
        f"team_chunk_{K}",
        [n0, X, ref, Theta],
        [x, rf, th, *(ca.horzcat(*col) for col in logs)],
        ["n0", "X", "ref", "Theta"],
        ["X_K", "ref_K", "Theta_K", *(step.name_out()[3:])],
    )

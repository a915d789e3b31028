"""One controller period of the whole team as a CasADi Function, and chunks of them.

Per period ``T`` (eq. 16-21 per follower, then eq. 3 for every robot):

1. every robot's measured state ``X + e`` (``[sensing]``, :mod:`runtime.imperfections`)
   and its message ``[X + e; U_prev]``; every follower's view of its leader's message
   over the link (``[communication]``: delayed, lost messages held);
2. every follower's relative state, sliding surface, fuzzy estimate ``d_hat``,
   input ``u_k`` (eq. 20) with ``Theta_n``, and ``Theta_{n+1}`` (eq. 21), from what it
   sees — one mapped call of :func:`runtime.sliding_mode.controller_step_function`;
3. the leader's input from its tracker (:mod:`runtime.leader`), the inputs bounded at
   the plant (``[actuators]``), the true ``d`` of eq. (8) for the log (generated
   ``uncertainty_d`` with the true Delta and pi);
4. the plant over ``T`` with the inputs held (:mod:`runtime.plant`), and the
   leader's reference unicycle;
5. for the log, the true ``l, psi`` and ``||Theta_q||`` of every column of
   ``Theta_{n+1}`` (:func:`theta_norm_function`).

Run-time parameters. Everything that varies between runs of one team is an input,
not a constant of the Function: the robots' parameters ``P`` (:data:`ROBOT_ROWS` rows
per robot: Delta of eq. 30, the amplitudes, frequency and phase of eq. 31, the input
bounds), the desired states ``x_d``, the radius ``r``, the initial state and, per
period, the measurement noise ``e`` and the message arrivals. What stays in the
Function is the team's structure (its size and leaders, the fuzzy grid, the links'
delays), the controller's gains (eq. 16-21, constants of the Python backend; the C
backend takes them at run time in ``fsmc_config``), the leader's reference and
tracker, ``T`` and ``dt``.

:func:`chunk_function` unrolls ``K`` periods into one Function, so Python is
entered once per ``K`` periods; the intermediate states stay inside CasADi.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from runtime.leader import leader_control_function, reference_step_function
from runtime.log import LOG_NAMES, row_counts
from runtime.model_functions import ModelFunctions
from runtime.plant import disturbance_mx, team_rk4_function
from runtime.scenario import Scenario
from runtime.sliding_mode import ControllerConfig, controller_step_function, nominal_d_function

#: Rows of the robots' run-time parameters ``P`` (one column per robot, leader first):
#: Delta = [eps, eps'] (eq. 30), pi's amplitudes [x, y, theta], omega, phase (eq. 31),
#: the input bounds [alpha_max, beta_max] (inf: none).
ROBOT_ROWS: tuple[str, ...] = (
    "eps", "eps_prime", "amp_x", "amp_y", "amp_theta", "omega", "phase",
    "alpha_max", "beta_max",
)  # fmt: skip
#: Entries of a robot's message over the link: ``[q (3), dq (3), U_prev (2)]``.
MESSAGE = 8
#: The team step's state, in order: inputs of these names, outputs ``<name>_next``.
STATE = ("X", "ref", "Theta", "U_prev", "V", "H")
#: The team step's per-period inputs: measurement noise ``e`` (6 x N), arrivals (F).
PER_PERIOD = ("e", "arrive")
#: The team step's run-time constants.
CONSTANTS = ("P", "x_d", "r")


@dataclass(frozen=True)
class TeamLayout:
    """Sizes of a scenario's team: N robots (leader first), F followers, M fuzzy rules, and
    the structure of its imperfections: the links' delays (periods), which followers have
    a link that is not ideal, whether any robot's sensing is noisy."""

    n_robots: int
    n_followers: int
    n_rules: int
    leader_index: tuple[int, ...]
    delays: tuple[int, ...] = ()
    linked: tuple[bool, ...] = ()
    noisy: bool = False

    @property
    def history(self) -> int:
        """Messages kept per robot for the delays: the longest delay."""
        return max(self.delays, default=0)

    @property
    def views_differ(self) -> bool:
        """Whether what a follower's controller sees may differ from the true states."""
        return self.noisy or any(self.linked)


def team_layout(scenario: Scenario) -> TeamLayout:
    """The team's sizes, each follower's leader (robot index) and the structure of its
    imperfections (:class:`TeamLayout`)."""
    links = scenario.communication()
    return TeamLayout(
        n_robots=len(scenario.robot_ids),
        n_followers=len(scenario.followers),
        n_rules=scenario.fuzzy.n_rules,
        leader_index=tuple(int(j) for j in scenario.leader_indices()),
        delays=scenario.delays(),
        linked=tuple(not c.ideal for c in links),
        noisy=not all(s.ideal for s in scenario.sensing()),
    )


def robot_parameters(scenario: Scenario, delta: np.ndarray) -> np.ndarray:
    """``P`` (:data:`ROBOT_ROWS` x N): the robots' run-time parameters, leader first."""
    cols = []
    for j, (pi, act) in enumerate(zip(scenario.disturbances(), scenario.actuators(), strict=True)):
        cols.append([*delta[j], *pi.amplitude, pi.omega, pi.phase, *act.limit])
    return np.array(cols, dtype=float).T


def team_plant_function(
    scenario: Scenario, funcs: ModelFunctions, *, integrate: bool = True
) -> ca.Function:
    """Everything of a period but the followers' controllers:
    ``team_plant(t, X[6 x N], ref[3], u_f[2 x F], P[9 x N], r) -> X_next, ref_next,
    u_leader[2], d[2F], U[2 x N], at_limit[N]``.

    The leader's input from its tracker, every robot's input bounded by its limits
    (``U``: the inputs the plant applies; ``at_limit``: 1 where a bound clipped either
    component), the true ``d`` of eq. (8) of every follower (for the log) and RK4 of eq.
    (3) for the whole team with the inputs held. The Python backend calls it after the
    mapped controller step; the C backend calls its CasADi C after ``fsmc_step`` of every
    follower. ``P`` holds the robots' parameters (:data:`ROBOT_ROWS`). With
    ``integrate=False`` ``X_next`` is ``X``: another plant (:mod:`runtime.sim.plants`)
    moves the robots.
    """
    lay = team_layout(scenario)
    N, F = lay.n_robots, lay.n_followers
    T = scenario.controller_period
    lidx = list(lay.leader_index)
    d_map = funcs.uncertainty_d.map(F)
    lead = leader_control_function(scenario.leader.reference, scenario.leader_controller)
    ref_step = reference_step_function(scenario.leader.reference, T)
    plant = team_rk4_function(funcs.robot_dynamics, N, scenario.dt, scenario.controller_every)
    t, X = ca.MX.sym("t"), ca.MX.sym("X", 6, N)
    ref, u_f = ca.MX.sym("ref", 3), ca.MX.sym("u_f", 2, F)
    P, r = ca.MX.sym("P", len(ROBOT_ROWS), N), ca.MX.sym("r")
    Delta, amp, omega, phase, limit = P[0:2, :], P[2:5, :], P[5, :], P[6, :], P[7:9, :]
    q, dq = X[0:3, :], X[3:6, :]
    q_i, dq_i = q[:, lidx], dq[:, lidx]
    u_lead = lead(t, q[:, 0], dq[:, 0], ref)
    U_cmd = ca.horzcat(u_lead, u_f)
    U = ca.fmin(ca.fmax(U_cmd, -limit), limit)
    clipped = ca.fabs(U_cmd) > limit
    at_limit = ca.logic_or(clipped[0, :], clipped[1, :])
    pi_t = disturbance_mx(t, amp, omega, phase)
    d = d_map(
        q_i,
        dq_i,
        q[:, 1:],
        dq[:, 1:],
        U[:, lidx],
        U[:, 1:],
        Delta[:, lidx],
        Delta[:, 1:],
        pi_t[:, lidx],
        pi_t[:, 1:],
        r,
    )
    x_next = plant(t, X, U, Delta, amp, omega, phase) if integrate else X
    outputs = [
        ca.densify(o) for o in (x_next, ref_step(t, ref), u_lead, ca.vec(d), U, ca.vec(at_limit))
    ]
    fn = ca.Function(
        "team_plant",
        [t, X, ref, u_f, P, r],
        outputs,
        ["t", "X", "ref", "u_f", "P", "r"],
        ["X_next", "ref_next", "u_leader", "d", "U", "at_limit"],
    )
    # a small team's plant is its SX expansion: the same operations as straight-line code,
    # evaluated by both backends (its C runs a 20 s line-circle ~10 % faster); a larger
    # team keeps the MX Function, whose mapped calls keep the C of 1000 robots small
    return fn.expand() if N <= EXPAND_ROBOTS else fn


#: Teams of at most this many robots get :func:`team_plant_function` as an SX Function.
EXPAND_ROBOTS = 16
#: Lanes of :func:`theta_norm_function`'s sum of squares: rule l is added to lane l mod 16
#: (the C backend's 32 lanes of both columns are 8 AVX registers).
NORM_LANES = 16


def theta_norm_function(n_rules: int) -> ca.Function:
    """``theta_norm(theta[M]) -> ||theta||``: the Euclidean norm of one column of Theta
    (eq. 13). The squares are summed in :data:`NORM_LANES` lanes, lane k holding rules
    k, k + L, k + 2 L, ... (L = NORM_LANES) in ascending order, and the lanes are then
    added in order 0, 1, ..., L - 1. The C backend's loop adds them in the same order (its
    lanes are independent, so they vectorise), and both give the same bits."""
    col = ca.SX.sym("theta", n_rules)
    lanes = [col[k] * col[k] for k in range(min(NORM_LANES, n_rules))]
    for i in range(len(lanes), n_rules):
        lanes[i % NORM_LANES] = lanes[i % NORM_LANES] + col[i] * col[i]
    acc = lanes[0]
    for lane in lanes[1:]:
        acc = acc + lane
    return ca.Function("theta_norm", [col], [ca.sqrt(acc)], ["theta"], ["norm"])


def team_step_function(
    scenario: Scenario, cfg: ControllerConfig, funcs: ModelFunctions, *, integrate: bool = True
) -> ca.Function:
    """``team_step(t, X, ref, Theta, U_prev, V, H, P, x_d, r, e, arrive) -> X_next,
    ref_next, Theta_next, U_prev_next, V_next, H_next, logs``.

    State: ``X`` (6 x N), ``ref`` (3), ``Theta`` (M x 2F), ``U_prev`` (2 x N, the inputs
    the plant applied in the previous period), ``V`` (:data:`MESSAGE` x F, the message each
    follower holds from its leader), ``H`` (:data:`MESSAGE` N x D, the robots' messages of
    the last D periods, newest first: the link's delay line). Constants: ``P``
    (:func:`robot_parameters`), ``x_d`` (2 x F), ``r``. Per period: ``e`` (6 x N, the
    measurement noise) and ``arrive`` (F, 1 where a message reaches the follower; only
    read for a follower whose link is not ideal).

    The mapped controller step of every follower on what it sees, then
    :func:`team_plant_function`. The logs (:data:`runtime.log.LOG_NAMES`: ``l, psi [F]``
    true, ``s, u, d, d_hat [2F]``, ``theta_norm [2F]``: the norm of each column of
    ``Theta_next``, ``u_leader [2]``, ``X [6N]``, then what the controllers saw:
    ``l_seen, psi_seen [F]``, ``x_seen [6F]`` (own state), ``leader_seen [8F]`` (the held
    message), and ``u_plant [2N]``, ``at_limit [N]``) are columns, follower-major (entry
    ``2f + j`` is component ``j`` of follower ``f``), taken at the start of the period.
    """
    lay = team_layout(scenario)
    N, F, M, D = lay.n_robots, lay.n_followers, lay.n_rules, lay.history
    T = scenario.controller_period
    lidx = list(lay.leader_index)
    nominal = nominal_d_function(funcs.uncertainty_d)
    ctrl = controller_step_function(
        funcs.relative_state, funcs.G_inv, T, cfg, scenario.fuzzy, nominal_d=nominal
    )
    ctrl_map = ctrl.map(F)
    plant = team_plant_function(scenario, funcs, integrate=integrate)

    t, X = ca.MX.sym("t"), ca.MX.sym("X", 6, N)
    ref, Theta = ca.MX.sym("ref", 3), ca.MX.sym("Theta", M, 2 * F)
    U_prev, V = ca.MX.sym("U_prev", 2, N), ca.MX.sym("V", MESSAGE, F)
    H = ca.MX.sym("H", MESSAGE * N, D)
    P, x_d, r = ca.MX.sym("P", len(ROBOT_ROWS), N), ca.MX.sym("x_d", 2, F), ca.MX.sym("r")
    e, arrive = ca.MX.sym("e", 6, N), ca.MX.sym("arrive", F)
    q, dq = X[0:3, :], X[3:6, :]
    seen = X + e if lay.noisy else X  # e = -0.0 adds exactly nothing
    msg = ca.vertcat(seen, U_prev)
    views = []
    for f, j in enumerate(lidx):
        if not lay.linked[f]:
            views.append(msg[:, j])
            continue
        k = lay.delays[f]
        sent = msg[:, j] if k == 0 else H[MESSAGE * j : MESSAGE * (j + 1), k - 1]
        views.append(ca.if_else(arrive[f], sent, V[:, f], True))  # an exact selection
    V_next = ca.horzcat(*views)
    H_next = ca.horzcat(ca.vec(msg), H[:, 0 : D - 1]) if D > 0 else H
    own = seen[:, 1:]
    u_f, s, d_hat, theta_next, x_rel = ctrl_map(
        V_next[0:3, :],
        V_next[3:6, :],
        own[0:3, :],
        own[3:6, :],
        x_d,
        Theta,
        r,
        V_next[6:8, :],  # u_i: the leader's previous input, as received over the link
    )
    if lay.views_differ:
        rel = funcs.relative_state.map(F)(q[:, lidx], dq[:, lidx], q[:, 1:], dq[:, 1:], r)
        l_true, psi_true = rel[0], rel[1]
    else:
        l_true, psi_true = x_rel[0, :], x_rel[1, :]
    x_next, ref_next, u_lead, d, U, at_limit = plant(t, X, ref, u_f, P, r)
    theta_norm = theta_norm_function(M).map(2 * F)(theta_next)
    outputs = [
        ca.densify(o)  # dense, so every entry is written (smc's d_hat is 0)
        for o in (
            x_next,
            ref_next,
            theta_next,
            U,
            V_next,
            H_next,
            l_true.T,
            psi_true.T,
            ca.vec(s),
            ca.vec(u_f),
            d,
            ca.vec(d_hat),
            ca.vec(theta_norm),
            u_lead,
            ca.vec(X),
            x_rel[0, :].T,
            x_rel[1, :].T,
            ca.vec(own),
            ca.vec(V_next),
            ca.vec(U),
            at_limit,
        )
    ]
    inputs = [t, X, ref, Theta, U_prev, V, H, P, x_d, r, e, arrive]
    names_in = ["t", *STATE, *CONSTANTS, *PER_PERIOD]
    names_out = [f"{n}_next" for n in STATE] + list(LOG_NAMES)
    return ca.Function("team_step", inputs, outputs, names_in, names_out)


def run_constants(scenario: Scenario, delta: np.ndarray) -> dict[str, np.ndarray | float]:
    """The team step's run-time constants (:data:`CONSTANTS`) of a run with ``delta``."""
    return {
        "P": robot_parameters(scenario, delta),
        "x_d": scenario.desired().T,
        "r": float(scenario.radius),
    }


def quiet_period(scenario: Scenario) -> dict[str, np.ndarray]:
    """Per-period inputs (:data:`PER_PERIOD`) of a period without noise or messages:
    ``e = -0.0`` (adds exactly nothing), no arrival."""
    lay = team_layout(scenario)
    return {"e": np.full((6, lay.n_robots), -0.0), "arrive": np.zeros(lay.n_followers)}


def split_logs(L: np.ndarray, scenario: Scenario) -> dict[str, np.ndarray]:
    """The log rows of :func:`chunk_function`'s ``L``, by name (:data:`LOG_NAMES`)."""
    lay = team_layout(scenario)
    counts = row_counts(lay.n_robots, lay.n_followers)
    bounds = np.cumsum([0, *counts.values()])
    return {n: L[a:b] for n, a, b in zip(counts, bounds[:-1], bounds[1:], strict=True)}


def initial_step_state(scenario: Scenario, X0: np.ndarray) -> dict[str, np.ndarray]:
    """The team step's state at ``t = 0`` (:data:`STATE`): the robots at ``X0``, the
    reference at the leader's pose, ``Theta = 0`` (eq. 13), ``U_prev = 0``, every follower
    holding its leader's initial state and ``U_prev = 0``, an empty delay line."""
    lay = team_layout(scenario)
    lidx = list(lay.leader_index)
    held = np.vstack([X0[:, lidx], np.zeros((2, lay.n_followers))])
    return {
        "X": np.array(X0, dtype=float),
        "ref": np.array(scenario.leader.pose, dtype=float),
        "Theta": np.zeros((lay.n_rules, 2 * lay.n_followers)),
        "U_prev": np.zeros((2, lay.n_robots)),
        "V": held,
        "H": np.zeros((MESSAGE * lay.n_robots, lay.history)),
    }


def _split(vec: ca.MX, step: ca.Function, names: tuple[str, ...]) -> dict[str, ca.MX]:
    """The inputs ``names`` of ``step`` from their column-major entries stacked in ``vec``."""
    out, i = {}, 0
    for n in names:
        rows, cols = step.size_in(n)
        out[n] = ca.reshape(vec[i : i + rows * cols], rows, cols)
        i += rows * cols
    return out


def pack(values: Mapping[str, np.ndarray | float], names: tuple[str, ...]) -> np.ndarray:
    """The entries of ``values[n]`` for ``n`` in ``names``, column-major, stacked: the
    packed state and constants of :func:`chunk_function`."""
    return np.concatenate([np.ravel(np.asarray(values[n], dtype=float), order="F") for n in names])


def unpack(vec: np.ndarray, step: ca.Function, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The inverse of :func:`pack` for the inputs ``names`` of ``step``."""
    out, i = {}, 0
    for n in names:
        rows, cols = step.size_in(n)
        out[n] = np.reshape(vec[i : i + rows * cols], (rows, cols), order="F")
        i += rows * cols
    return out


def chunk_function(step: ca.Function, K: int, T: float) -> ca.Function:
    """``K`` periods of ``step`` unrolled: ``team_chunk(n0, S, C, W[w x K]) -> S_K, L[l x K]``.

    ``S`` is the step's state (:data:`STATE`) and ``C`` its constants
    (:data:`CONSTANTS`), packed (:func:`pack`); column ``k`` of ``W`` is period ``k``'s
    ``e`` (column-major) then ``arrive``; column ``k`` of ``L`` is the step's logs of
    period ``k`` (:data:`runtime.log.LOG_NAMES`, each in its rows, one after the other).
    ``n0`` is the index of the chunk's first period; period ``n`` starts at ``t = n * T``
    (the product, rounded once, exactly as the C backend computes it). One packed call
    per period keeps the unrolled Function quick to build.
    """
    syms = {n: ca.MX.sym(n, step.size_in(n)) for n in (*STATE, *CONSTANTS, *PER_PERIOD)}
    S = ca.MX.sym("S", sum(syms[n].numel() for n in STATE))
    C = ca.MX.sym("C", sum(syms[n].numel() for n in CONSTANTS))
    w = sum(syms[n].numel() for n in PER_PERIOD)
    t = ca.MX.sym("t")
    Wk = ca.MX.sym("W", w)
    args = {"t": t} | _split(S, step, STATE) | _split(C, step, CONSTANTS)
    res = step.call(args | _split(Wk, step, PER_PERIOD))
    n_state = len(STATE)
    names = step.name_out()
    packed = ca.Function(
        "team_step_packed",
        [t, S, C, Wk],
        [
            ca.vertcat(*(ca.vec(res[n]) for n in names[:n_state])),
            ca.vertcat(*(ca.vec(res[n]) for n in names[n_state:])),
        ],
    )
    n0, W = ca.MX.sym("n0"), ca.MX.sym("W", w, K)
    cur, logs = S, []
    for k in range(K):
        cur, L = packed((n0 + k) * T, cur, C, W[:, k])
        logs.append(L)
    return ca.Function(
        f"team_chunk_{K}", [n0, S, C, W], [cur, ca.horzcat(*logs)],
        ["n0", "S", "C", "W"], ["S_K", "L"],
    )  # fmt: skip

"""The team of a scenario whatever its schemes and order: models, plant, step, stop checks.

One step builder for every team (:func:`team_step_function`): the paper's teams (every
follower l-psi, a model of order 2) are the case of one l-psi group of order 2.

- followers with one leader use the scenario's ``model`` (l-psi), followers with
  ``leader = [i, j]`` its ``model_ll`` (l-l, :mod:`runtime.control.ll_scheme`); both models have
  one order;
- each group's controllers are one mapped call of
  :func:`runtime.control.law.follower_step_function`, their outputs put back in
  follower order (``Theta`` columns ``2f, 2f + 1`` are follower ``f``'s);
- order 2: the leader's tracker of :func:`runtime.control.leader.leader_control_function`, RK4
  of eq. 3 (:func:`runtime.team.plant.team_rk4_function`);
- order 1 (velocity inputs, eq. 1): the leader tracks its reference kinematically
  (:func:`runtime.control.leader.leader_velocity_function`), every robot's pose follows
  ``robot_kinematics`` by RK4 with the input held (:func:`kinematic_rk4_function`); the
  state's rows 3-5 hold ``qdot`` at the end of the period (the log's rates), zero at
  ``t = 0``.

In the log an l-l follower's ``l`` and ``psi`` rows hold ``l_ik`` and ``l_jk``. The stop
checks (:func:`chunk_problem`) are those of :func:`runtime.team.stops.first_bad` plus, for an
l-l follower, ``l_jk <= r`` and ``|sin gamma_k| < SIN_GAMMA_MIN`` (its singular set).

Every team runs under the scenario's ``[sensing]`` and ``[communication]``: a follower's
controller sees its reference robots' messages ``[X + e; U_prev]`` over its link (an l-l
follower's two messages share the link: both arrive or neither), the log's ``l, psi`` are
the true ones. The C backend runs these teams too (its plant is
:func:`team_plant_function`, its controllers the C of
:mod:`runtime.fsmc.model`, the l-l one in a translation unit of its own).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.control.law import group_step_function
from runtime.control.leader import (
    leader_control_function,
    leader_velocity_function,
    reference_step_function,
)
from runtime.control.ll_scheme import SIN_GAMMA_MIN, sin_gamma
from runtime.control.sliding_mode import ControllerConfig
from runtime.model.functions import ModelFunctions, SchemeFunctions
from runtime.model.loader import load_model
from runtime.scenario.spec import Scenario
from runtime.team.layout import (
    CONSTANTS,
    MESSAGE,
    PER_PERIOD,
    ROBOT_ROWS,
    STATE,
    TeamLayout,
    team_layout,
    theta_norms,
)
from runtime.team.log import LOG_NAMES
from runtime.team.plant import disturbance_mx, rk4, team_rk4_function
from runtime.team.stops import CLOSE, SEEN_CLOSE, SINGULAR, SPEED, Problem, first_bad, speeds


@dataclass(frozen=True)
class TeamModels:
    """The models of a team: ``lpsi`` for one-leader followers, ``ll`` for two-leader ones."""

    lpsi: SchemeFunctions
    ll: SchemeFunctions | None

    @property
    def order(self) -> int:
        return self.lpsi.order

    def of(self, scheme: str) -> SchemeFunctions:
        model = self.lpsi if scheme == "l-psi" else self.ll
        assert model is not None  # load_team_models loads ll when a follower needs it
        return model


def load_team_models(scenario: Scenario) -> TeamModels:
    """The scenario's ``model`` and (with an l-l follower) ``model_ll``, checked to be of
    the schemes their followers use and of one order."""
    lpsi = load_model(scenario.model).functions
    if lpsi.scheme != "l-psi":
        raise FormationError(
            f"scenario {scenario.name!r}: model {scenario.model!r} is of the {lpsi.scheme} "
            "scheme; `model` names the l-psi model (followers with one leader), `model_ll` "
            "the l-l model (followers with leader = [i, j])"
        )
    ll = None
    if scenario.has_ll:
        ll = load_model(scenario.model_ll).functions
        if ll.scheme != "l-l":
            raise FormationError(
                f"scenario {scenario.name!r}: model_ll = {scenario.model_ll!r} is of the "
                f"{ll.scheme} scheme, the followers with leader = [i, j] need an l-l model"
            )
        if ll.order != lpsi.order:
            raise FormationError(
                f"scenario {scenario.name!r}: model {scenario.model!r} has order {lpsi.order} "
                f"and model_ll {scenario.model_ll!r} order {ll.order}; a team has one order"
            )
    return TeamModels(lpsi, ll)


def runs_on_paper_team(scenario: Scenario) -> bool:
    """Whether the scenario is one of the paper's kind: l-psi followers, a model of order 2."""
    if scenario.has_ll:
        return False
    return load_model(scenario.model).order == 2


def paper_functions(scenario: Scenario) -> ModelFunctions | None:
    """The model functions of a team of the paper's kind, else None (the runner then
    runs the team's models as they are)."""
    return load_model(scenario.model).model_functions if runs_on_paper_team(scenario) else None


# --------------------------------------------------------------------------- plant


def kinematic_rk4_function(robot_kinematics: ca.Function, dt: float, substeps: int) -> ca.Function:
    """One robot of a first-order model over a controller period, as straight-line SX:
    ``robot_rk4(t, x[6], u[2], Delta[2], amp[3], omega, phase) -> x_next`` (the signature
    of :func:`runtime.team.plant.robot_rk4_function`): ``substeps`` RK4 steps of ``dt`` of eq. 1
    on the pose ``x[0:3]`` with ``u`` held and ``pi(tau) = amp sin(omega tau + phase)``
    (eq. 31); ``x_next[3:6]`` is ``qdot`` at the end of the period."""
    t, x0, u = ca.SX.sym("t"), ca.SX.sym("x", 6), ca.SX.sym("u", 2)
    delta, amp = ca.SX.sym("Delta", 2), ca.SX.sym("amp", 3)
    omega, phase = ca.SX.sym("omega"), ca.SX.sym("phase")

    def f(q: ca.SX, tau: ca.SX) -> ca.SX:
        return robot_kinematics(q, u, delta, amp * ca.sin(omega * tau + phase))

    q = rk4(f, x0[0:3], t, dt, substeps)
    x = ca.vertcat(q, f(q, t + substeps * dt))
    return ca.Function(
        "robot_rk4",
        [t, x0, u, delta, amp, omega, phase],
        [x],
        ["t", "x", "u", "Delta", "amp", "omega", "phase"],
        ["x_next"],
        {"cse": True},
    )


def _team_rk4(models: TeamModels, n: int, sc: Scenario) -> ca.Function:
    """``plant_step(t, X, U, Delta, amp, omega, phase) -> X_next`` of the team's order."""
    if models.order == 2:
        return team_rk4_function(models.lpsi.plant, n, sc.dt, sc.controller_every)
    rk4 = kinematic_rk4_function(models.lpsi.plant, sc.dt, sc.controller_every).map(n)
    t, X, U = ca.MX.sym("t"), ca.MX.sym("X", 6, n), ca.MX.sym("U", 2, n)
    delta, amp = ca.MX.sym("Delta", 2, n), ca.MX.sym("amp", 3, n)
    omega, phase = ca.MX.sym("omega", 1, n), ca.MX.sym("phase", 1, n)
    x_next = rk4(t, X, U, delta, amp, omega, phase)
    return ca.Function(
        "plant_step", [t, X, U, delta, amp, omega, phase], [x_next],
        ["t", "X", "U", "Delta", "amp", "omega", "phase"], ["X_next"],
    )  # fmt: skip


def _groups(scenario: Scenario) -> dict[str, list[int]]:
    """Follower indices of each scheme, in file order."""
    out: dict[str, list[int]] = {"l-psi": [], "l-l": []}
    for f, spec in enumerate(scenario.followers):
        out[spec.scheme].append(f)
    return {k: v for k, v in out.items() if v}


def _references(scenario: Scenario, scheme: str, fs: list[int]) -> list[list[int]]:
    """Robot indices of each reference robot (one list per reference) of followers ``fs``."""
    first = scenario.leader_indices()
    refs = [[int(first[f]) for f in fs]]
    if scheme == "l-l":
        second = scenario.second_leader_indices()
        refs.append([int(second[f]) for f in fs])
    return refs


def _reorder(parts: dict[str, ca.MX], groups: dict[str, list[int]], F: int, w: int) -> ca.MX:
    """Columns (``w`` per follower) of each group's output put back in follower order (one
    group of every follower in order: its output as it is)."""
    if len(groups) == 1:
        ((scheme, fs),) = groups.items()
        if fs == list(range(F)):
            return parts[scheme]
    cols: dict[int, ca.MX] = {}
    for scheme, fs in groups.items():
        for n, f in enumerate(fs):
            cols[f] = parts[scheme][:, w * n : w * (n + 1)]
    return ca.horzcat(*(cols[f] for f in range(F)))


def _theta_cols(fs: list[int]) -> list[int]:
    return [c for f in fs for c in (2 * f, 2 * f + 1)]


def _columns(block: ca.MX, cols: list[int]) -> ca.MX:
    """Columns ``cols`` of ``block``: the block itself when they are all of them in order."""
    return block if cols == list(range(block.shape[1])) else block[:, cols]


def _per_follower(block: ca.MX, refs: list[list[int]], n: int) -> ca.MX:
    """The reference robots' columns of ``block``, follower by follower (``n`` followers)."""
    return ca.horzcat(*[ca.horzcat(*[block[:, r[m]] for r in refs]) for m in range(n)])


#: Teams of at most this many robots get :func:`team_plant_function` as an SX Function.
EXPAND_ROBOTS = 16


def team_models(models: TeamModels | ModelFunctions) -> TeamModels:
    """``models``, or an l-psi model of order 2 given as its
    :class:`~runtime.model.functions.ModelFunctions`, as the models of a team."""
    if isinstance(models, TeamModels):
        return models
    f = models
    lpsi = SchemeFunctions(
        f.name, "l-psi", 2, f.relative_state, f.G_inv, f.uncertainty_d, f.robot_dynamics
    )
    return TeamModels(lpsi, None)


def _true_d(
    scenario: Scenario, models: TeamModels, t: ca.MX, X: ca.MX, U: ca.MX, P: ca.MX, r: ca.MX
) -> ca.MX:
    """The true ``d`` of eq. (8) of every follower (``2 x F``, follower order) from its own
    model: the generated ``uncertainty_d`` with the true Delta and ``pi(t)`` (eq. 30, 31),
    the robots' states ``X`` and the inputs ``U`` the plant applies."""
    q, dq = X[0:3, :], X[3:6, :]
    Delta, amp, omega, phase = P[0:2, :], P[2:5, :], P[5, :], P[6, :]
    pi_t = disturbance_mx(t, amp, omega, phase)
    groups = _groups(scenario)
    d_parts: dict[str, ca.MX] = {}
    for scheme, fs in groups.items():
        funcs = models.of(scheme)
        refs = _references(scenario, scheme, fs)
        ks = [f + 1 for f in fs]
        args: list = []
        for idx in refs:
            args += [q[:, idx], dq[:, idx]] if models.order == 2 else [q[:, idx]]
        args += [q[:, ks], dq[:, ks]] if models.order == 2 else [q[:, ks]]
        for block in (U, Delta, pi_t):
            args += [block[:, idx] for idx in refs] + [block[:, ks]]
        d_parts[scheme] = funcs.uncertainty_d.map(len(fs))(*args, r)
    return _reorder(d_parts, groups, len(scenario.followers), 1)


def true_d_function(scenario: Scenario, models: TeamModels | ModelFunctions) -> ca.Function:
    """``true_d(t, X[6 x N], U[2 x N], P, r) -> d[2F]``: the log's ``d`` of one period
    (:func:`team_plant_function`'s, the same operations expanded the same way: the same
    bits), for the periods a run logs."""
    models = team_models(models)
    N = len(scenario.robot_ids)
    t, X, U = ca.MX.sym("t"), ca.MX.sym("X", 6, N), ca.MX.sym("U", 2, N)
    P, r = ca.MX.sym("P", len(ROBOT_ROWS), N), ca.MX.sym("r")
    d = ca.densify(ca.vec(_true_d(scenario, models, t, X, U, P, r)))
    fn = ca.Function("true_d", [t, X, U, P, r], [d], ["t", "X", "U", "P", "r"], ["d"])
    return fn.expand() if N <= EXPAND_ROBOTS else fn


def team_plant_function(
    scenario: Scenario,
    models: TeamModels | ModelFunctions,
    integrate: bool = True,
    with_d: bool = True,
) -> ca.Function:
    """Everything of a period but the followers' controllers:
    ``team_plant(t, X[6 x N], ref[3], u_f[2 x F], P[9 x N], r) -> X_next, ref_next,
    u_leader[2], d[2F], U[2 x N], at_limit[N]``.

    The leader's input from its tracker, every robot's input bounded by its limits
    (``U``: the inputs the plant applies; ``at_limit``: 1 where a bound clipped either
    component), the true ``d`` of eq. (8) of every follower from its own model (for the
    log) and the team's plant over a period with the inputs held (RK4 of eq. 3, or of eq.
    1 at order 1; ``integrate=False``: none, ``X_next = X``, for a plant outside CasADi).
    The Python backend calls it after the mapped controller steps; the C backend calls
    its CasADi C after ``fsmc_step`` of every follower. ``P`` holds the robots' parameters
    (:data:`runtime.team.layout.ROBOT_ROWS`). A team of at most :data:`EXPAND_ROBOTS` robots gets
    its SX expansion: the same operations as straight-line code, evaluated by both
    backends (its C runs a 20 s line-circle ~10 % faster); a larger team keeps the MX
    Function, whose mapped calls keep the C of 1000 robots small. ``with_d=False`` leaves
    ``d`` out (zeros): the Python backend computes it for the logged periods only
    (:func:`true_d_function`)."""
    models = team_models(models)
    lay = team_layout(scenario)
    N, F = lay.n_robots, lay.n_followers
    T = scenario.controller_period
    ref_fn = scenario.leader.reference
    if models.order == 2:
        lead = leader_control_function(ref_fn, scenario.leader_controller)
    else:
        lead = leader_velocity_function(ref_fn, scenario.leader_controller)
    ref_step = reference_step_function(ref_fn, T)
    plant = _team_rk4(models, N, scenario) if integrate else None
    t, X = ca.MX.sym("t"), ca.MX.sym("X", 6, N)
    ref, u_f = ca.MX.sym("ref", 3), ca.MX.sym("u_f", 2, F)
    P, r = ca.MX.sym("P", len(ROBOT_ROWS), N), ca.MX.sym("r")
    Delta, amp, omega, phase, limit = P[0:2, :], P[2:5, :], P[5, :], P[6, :], P[7:9, :]
    q, dq = X[0:3, :], X[3:6, :]
    u_lead = lead(t, q[:, 0], dq[:, 0], ref)
    U_cmd = ca.horzcat(u_lead, u_f)
    U = ca.fmin(ca.fmax(U_cmd, -limit), limit)
    clipped = ca.fabs(U_cmd) > limit
    at_limit = ca.logic_or(clipped[0, :], clipped[1, :])
    d = _true_d(scenario, models, t, X, U, P, r) if with_d else ca.MX.zeros(2, F)
    x_next = X if plant is None else plant(t, X, U, Delta, amp, omega, phase)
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
    return fn.expand() if N <= EXPAND_ROBOTS else fn


def link_views(lay: TeamLayout, msg: ca.MX, V: ca.MX, H: ca.MX, arrive: ca.MX) -> ca.MX:
    """``V_next``: every message a follower holds (the columns of :attr:`TeamLayout.views`):
    over an ideal link this period's ``msg`` of the robot; else, when the follower's message
    arrives (``arrive[f]``; an l-l follower's two messages share its link), the one of
    period ``n - delay`` (``msg`` for no delay, else the delay line ``H``), else the one it
    holds (``V``)."""
    views = []
    for col, (f, j) in enumerate(lay.views):
        if not lay.linked[f]:
            views.append(msg[:, j])
            continue
        k = lay.delays[f]
        sent = msg[:, j] if k == 0 else H[MESSAGE * j : MESSAGE * (j + 1), k - 1]
        views.append(ca.if_else(arrive[f], sent, V[:, col], True))  # an exact selection
    return ca.horzcat(*views)


def _view_columns(lay: TeamLayout, fs: list[int], scheme: str) -> list[list[int]]:
    """Columns of ``V`` of each reference robot (one list per reference) of followers ``fs``."""
    second = {f: c for c, (f, _) in enumerate(lay.views) if c >= lay.n_followers}
    cols = [list(fs)]
    if scheme == "l-l":
        cols.append([second[f] for f in fs])
    return cols


def team_step_function(
    scenario: Scenario,
    cfg: ControllerConfig,
    models: TeamModels | ModelFunctions,
    integrate: bool = True,
    channels: tuple[str, ...] = LOG_NAMES,
    plant: ca.Function | None = None,
) -> ca.Function:
    """``team_step(t, X, ref, Theta, U_prev, V, H, P, x_d, r, e, arrive) -> X_next,
    ref_next, Theta_next, U_prev_next, V_next, H_next, logs`` of any team (module
    docstring), under the scenario's ``[sensing]`` and ``[communication]``.

    State: ``X`` (6 x N), ``ref`` (3), ``Theta`` (M x 2F), ``U_prev`` (2 x N, the inputs
    the plant applied in the previous period), ``V`` (:data:`~runtime.team.layout.MESSAGE` x R,
    the message each follower holds from each reference robot, :attr:`TeamLayout.views`),
    ``H`` (:data:`~runtime.team.layout.MESSAGE` N x D, the robots' messages of the last D periods,
    newest first: the link's delay line). Constants: ``P``
    (:func:`runtime.team.layout.robot_parameters`), ``x_d`` (2 x F), ``r``. Per period: ``e``
    (6 x N, the measurement noise) and ``arrive`` (F, 1 where a message reaches the
    follower; only read for a follower whose link is not ideal).

    Every robot's measured state ``X + e`` and message ``[X + e; U_prev]``, each
    follower's view of its reference robots' messages over its link
    (:func:`link_views`), the controllers of each scheme on what they see (one mapped
    call; their reference robots' inputs ``U_ref`` as received, used by ``ra-smc-ff``),
    the true relative state for the log and the stop checks, then
    :func:`team_plant_function`. The logs (:data:`runtime.team.log.LOG_NAMES`: ``l, psi [F]``
    true, ``s, u, d, d_hat [2F]``, ``theta_norm [2F]``: the norm of each column of
    ``Theta_next``, ``u_leader [2]``, ``X [6N]``, then what the controllers saw:
    ``l_seen, psi_seen [F]``, ``x_seen [6F]`` (own state), ``leader_seen [8F]`` (the
    message held from the first reference robot), and ``u_plant [2N]``, ``at_limit [N]``)
    are columns, follower-major (entry ``2f + j`` is component ``j`` of follower ``f``),
    taken at the start of the period. ``channels`` (a subsequence of
    :data:`runtime.team.log.LOG_NAMES`) are the logs it outputs, in that order: the Python
    backend's step leaves out those :mod:`runtime.sim.channels` derives. ``plant`` is
    ``team_plant_function(scenario, models, integrate, "d" in channels)`` built already
    (None: built here)."""
    models = team_models(models)
    lay = team_layout(scenario)
    N, F, M, D = lay.n_robots, lay.n_followers, lay.n_rules, lay.history
    T = scenario.controller_period
    t, X = ca.MX.sym("t"), ca.MX.sym("X", 6, N)
    ref, Theta = ca.MX.sym("ref", 3), ca.MX.sym("Theta", M, 2 * F)
    U_prev, V = ca.MX.sym("U_prev", 2, N), ca.MX.sym("V", MESSAGE, len(lay.views))
    H = ca.MX.sym("H", MESSAGE * N, D)
    P, x_d, r = ca.MX.sym("P", len(ROBOT_ROWS), N), ca.MX.sym("x_d", 2, F), ca.MX.sym("r")
    e, arrive = ca.MX.sym("e", 6, N), ca.MX.sym("arrive", F)
    q, dq = X[0:3, :], X[3:6, :]
    seen = X + e if lay.noisy else X  # e = -0.0 adds exactly nothing
    msg = ca.vertcat(seen, U_prev)
    V_next = link_views(lay, msg, V, H, arrive)
    H_next = ca.horzcat(ca.vec(msg), H[:, 0 : D - 1]) if D > 0 else H
    own = seen[:, 1:]
    groups = _groups(scenario)
    outs: dict[str, dict[str, ca.MX]] = {}
    true_rel: dict[str, ca.MX] = {}
    for scheme, fs in groups.items():
        fcfg = scenario.fuzzy if scheme == "l-psi" else scenario.fuzzy_ll
        funcs = models.of(scheme)
        cols = _view_columns(lay, fs, scheme)
        n = len(fs)
        ks = [f + 1 for f in fs]
        try:
            ctrl = group_step_function(funcs, T, cfg, fcfg, n)
        except ValueError as exc:
            raise FormationError(f"scenario {scenario.name!r}: {exc}") from None
        group_args = [
            _per_follower(V_next[0:3, :], cols, n),
            _per_follower(V_next[3:6, :], cols, n),
            own[0:3, fs],
            own[3:6, fs],
            x_d[:, fs],
            _columns(Theta, _theta_cols(fs)),
            ca.repmat(r, 1, n),
            _per_follower(V_next[6:8, :], cols, n),
        ]
        res = ctrl.call(group_args, True, False)  # inlined: no copy of Theta into a call
        outs[scheme] = dict(zip(["u", "s", "d_hat", "Theta_next", "x"], res, strict=True))
        if lay.views_differ:
            refs = _references(scenario, scheme, fs)
            args: list = []
            for idx in [*refs, ks]:
                args += [q[:, idx], dq[:, idx]] if funcs.order == 2 else [q[:, idx]]
            rel = funcs.relative_state.map(n)(*args, r)
            true_rel[scheme] = ca.vertcat(rel[0], rel[1])
    pick = {k: {sc: o[k] for sc, o in outs.items()} for k in ("u", "s", "d_hat", "x")}
    u_f = _reorder(pick["u"], groups, F, 1)
    s = _reorder(pick["s"], groups, F, 1)
    d_hat = _reorder(pick["d_hat"], groups, F, 1)
    x_rel = _reorder(pick["x"], groups, F, 1)
    x_true = _reorder(true_rel, groups, F, 1) if lay.views_differ else x_rel
    theta_next = _reorder({k: o["Theta_next"] for k, o in outs.items()}, groups, F, 2)
    if plant is None:
        plant = team_plant_function(scenario, models, integrate, "d" in channels)
    x_next, ref_next, u_lead, d, U, at_limit = plant(t, X, ref, u_f, P, r)
    logs = {
        "l": x_true[0, :].T, "psi": x_true[1, :].T, "s": ca.vec(s), "u": ca.vec(u_f), "d": d,
        "d_hat": ca.vec(d_hat), "u_leader": u_lead, "X_log": ca.vec(X),
        "l_seen": x_rel[0, :].T, "psi_seen": x_rel[1, :].T, "x_seen": ca.vec(own),
        "leader_seen": ca.vec(V_next[:, :F]), "u_plant": ca.vec(U), "at_limit": at_limit,
    }  # fmt: skip
    if "theta_norm" in channels:
        logs["theta_norm"] = ca.vec(theta_norms(theta_next))
    unknown = [n for n in channels if n not in LOG_NAMES]
    if unknown or list(channels) != [n for n in LOG_NAMES if n in channels]:
        raise ValueError(f"channels {channels} are not in the order of {LOG_NAMES}")
    state_next = (x_next, ref_next, theta_next, U, V_next, H_next)
    outputs = [ca.densify(o) for o in (*state_next, *(logs[n] for n in channels))]
    inputs = [t, X, ref, Theta, U_prev, V, H, P, x_d, r, e, arrive]
    names_in = ["t", *STATE, *CONSTANTS, *PER_PERIOD]
    names_out = [f"{n}_next" for n in STATE] + list(channels)
    return ca.Function("team_step", inputs, outputs, names_in, names_out)


# --------------------------------------------------------------------------- stop checks


def ll_sin_gamma(x_rows: np.ndarray, scenario: Scenario) -> np.ndarray:
    """``sin gamma_k`` of every follower (``nan`` for l-psi ones) from ``X_log`` rows
    ``(6 N, K) -> (F, K)``."""
    K = x_rows.shape[1]
    poses = x_rows.reshape(-1, 6, K)[:, 0:3, :]  # (N, 3, K)
    out = np.full((len(scenario.followers), K), np.nan)
    with np.errstate(invalid="ignore"):  # periods after a blow-up may hold NaN
        _fill_sin_gamma(out, poses, scenario)
    return out


def _fill_sin_gamma(out: np.ndarray, poses: np.ndarray, scenario: Scenario) -> None:
    first, second = scenario.leader_indices(), scenario.second_leader_indices()
    for f in range(len(scenario.followers)):
        if second[f] >= 0:
            out[f] = sin_gamma(poses[first[f]], poses[second[f]], poses[f + 1], scenario.radius)


def chunk_problem(rows: dict[str, np.ndarray], scenario: Scenario) -> Problem | None:
    """The first problem of a chunk's log rows (period index within the chunk), by
    :func:`runtime.team.stops.first_bad` and, for l-l followers, ``l_jk <= r`` (:data:`CLOSE`)
    and ``|sin gamma_k| < SIN_GAMMA_MIN`` (:data:`SINGULAR`); in one period, a close
    follower first, then a singular one, then the other kinds."""
    bad = first_bad(rows, scenario.radius, scenario.speed_limit)
    K = rows["l"].shape[1]
    found: Problem | None = None
    if bad is not None:
        j, kind, f = bad
        l_val = None
        if kind in (CLOSE, SEEN_CLOSE) and f is not None:
            l_val = float(rows["l" if kind == CLOSE else "l_seen"][f, j])
        speed = float(speeds(rows["X_log"])[f, j]) if kind == SPEED and f is not None else None
        found = Problem(j, kind, f, l_val, speed)
    if not scenario.has_ll:
        return found
    ll = scenario.second_leader_indices() >= 0
    close = (rows["psi"] <= scenario.radius) & ll[:, None]
    sg = ll_sin_gamma(rows["X_log"], scenario)
    with np.errstate(invalid="ignore"):
        singular = (np.abs(sg) < SIN_GAMMA_MIN) & ll[:, None]
    last = found.period if found is not None else K
    for j in range(min(last + 1, K)):
        if found is not None and j == last and found.kind == CLOSE:
            return found
        if close[:, j].any():
            f = int(np.argmax(close[:, j]))
            return Problem(j, CLOSE, f, float(rows["psi"][f, j]))
        if singular[:, j].any():
            f = int(np.argmax(singular[:, j]))
            return Problem(j, SINGULAR, f, sin_gamma=float(sg[f, j]))
    return found

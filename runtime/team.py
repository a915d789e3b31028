"""The team of a scenario whatever its schemes and order: models, plant, step, stop checks.

The paper's teams (every follower l-psi, a model of order 2) run on
:func:`runtime.step.team_step_function`. Every other team runs on
:func:`scheme_team_step_function`, which has the same signature and log outputs:

- followers with one leader use the scenario's ``model`` (l-psi), followers with
  ``leader = [i, j]`` its ``model_ll`` (l-l, :mod:`runtime.ll_scheme`); both models have
  one order;
- each group's controllers are one mapped call of
  :func:`runtime.scheme_control.follower_step_function`, their outputs put back in
  follower order (``Theta`` columns ``2f, 2f + 1`` are follower ``f``'s);
- order 2: the leader's tracker of :func:`runtime.leader.leader_control_function`, RK4
  of eq. 3 (:func:`runtime.plant.team_rk4_function`);
- order 1 (velocity inputs, eq. 1): the leader tracks its reference kinematically
  (:func:`runtime.leader.leader_velocity_function`), every robot's pose follows
  ``robot_kinematics`` by RK4 with the input held (:func:`kinematic_rk4_function`); the
  state's rows 3-5 hold ``qdot`` at the end of the period (the log's rates), zero at
  ``t = 0``.

In the log an l-l follower's ``l`` and ``psi`` rows hold ``l_ik`` and ``l_jk``. The stop
checks (:func:`chunk_problem`) are those of :func:`runtime.outcome.first_bad` plus, for an
l-l follower, ``l_jk <= r`` and ``|sin gamma_k| < SIN_GAMMA_MIN`` (its singular set).

These teams run in the paper's ideal ``[sensing]`` and ``[communication]`` (every
follower sees the true states and its reference robots' inputs of the previous period,
``U_prev``); the C backend runs them too (:func:`check_c_team`: its plant is
:func:`scheme_team_plant_function`, its controllers the C of
:mod:`runtime.fsmc.scheme_model`, the l-l one in a translation unit of its own).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.leader import (
    leader_control_function,
    leader_velocity_function,
    reference_step_function,
)
from runtime.ll_scheme import SIN_GAMMA_MIN, sin_gamma
from runtime.log import LOG_NAMES
from runtime.model_functions import ModelFunctions, load_model_functions
from runtime.outcome import CLOSE, SEEN_CLOSE, SINGULAR, SPEED, Problem, first_bad, speeds
from runtime.plant import disturbance_mx, rk4, team_rk4_function
from runtime.scenario import Scenario
from runtime.scheme_control import follower_step_function
from runtime.scheme_models import SchemeFunctions, load_scheme_functions
from runtime.sliding_mode import ControllerConfig
from runtime.step import (
    CONSTANTS,
    MESSAGE,
    PER_PERIOD,
    ROBOT_ROWS,
    STATE,
    team_layout,
    theta_norm_function,
)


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
    lpsi = load_scheme_functions(scenario.model)
    if lpsi.scheme != "l-psi":
        raise FormationError(
            f"scenario {scenario.name!r}: model {scenario.model!r} is of the {lpsi.scheme} "
            "scheme; `model` names the l-psi model (followers with one leader), `model_ll` "
            "the l-l model (followers with leader = [i, j])"
        )
    ll = None
    if scenario.has_ll:
        ll = load_scheme_functions(scenario.model_ll)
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
    return load_scheme_functions(scenario.model).order == 2


def paper_functions(scenario: Scenario) -> ModelFunctions | None:
    """The model functions of a team of the paper's kind, else None (the runner then
    assembles :func:`scheme_team_step_function`)."""
    return load_model_functions(scenario.model) if runs_on_paper_team(scenario) else None


def with_model(scenario: Scenario, model: str | None) -> Scenario:
    """The scenario on another (l-psi) model, e.g. ``"kinematic"``; ``None`` keeps it."""
    if model is None:
        return scenario
    load_scheme_functions(model)  # a clear error for an unknown model
    return dataclasses.replace(scenario, model=model)


# --------------------------------------------------------------------------- plant


def kinematic_rk4_function(robot_kinematics: ca.Function, dt: float, substeps: int) -> ca.Function:
    """One robot of a first-order model over a controller period, as straight-line SX:
    ``robot_rk4(t, x[6], u[2], Delta[2], amp[3], omega, phase) -> x_next`` (the signature
    of :func:`runtime.plant.robot_rk4_function`): ``substeps`` RK4 steps of ``dt`` of eq. 1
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
    """Columns (``w`` per follower) of each group's output put back in follower order."""
    cols: dict[int, ca.MX] = {}
    for scheme, fs in groups.items():
        for n, f in enumerate(fs):
            cols[f] = parts[scheme][:, w * n : w * (n + 1)]
    return ca.horzcat(*(cols[f] for f in range(F)))


def _theta_cols(fs: list[int]) -> list[int]:
    return [c for f in fs for c in (2 * f, 2 * f + 1)]


def _per_follower(block: ca.MX, refs: list[list[int]], n: int) -> ca.MX:
    """The reference robots' columns of ``block``, follower by follower (``n`` followers)."""
    return ca.horzcat(*[ca.horzcat(*[block[:, r[m]] for r in refs]) for m in range(n)])


def scheme_team_plant_function(
    scenario: Scenario, models: TeamModels, *, integrate: bool = True
) -> ca.Function:
    """``team_plant(t, X[6 x N], ref[3], u_f[2 x F], P, r) -> X_next, ref_next, u_leader[2],
    d[2F], U[2 x N], at_limit[N]`` (the signature of :func:`runtime.step.team_plant_function`)
    for any team: the leader's input, every input bounded, the true ``d`` of every follower
    from its own model (for the log) and the team's plant over a period (``integrate=False``:
    none, ``X_next = X``, another plant moves the robots)."""
    lay = team_layout(scenario)
    N, F = lay.n_robots, lay.n_followers
    T = scenario.controller_period
    ref_fn = scenario.leader.reference
    if models.order == 2:
        lead = leader_control_function(ref_fn, scenario.leader_controller)
    else:
        lead = leader_velocity_function(ref_fn, scenario.leader_controller)
    ref_step = reference_step_function(ref_fn, T)
    plant = _team_rk4(models, N, scenario)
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
    d = _reorder(d_parts, groups, F, 1)
    x_next = plant(t, X, U, Delta, amp, omega, phase) if integrate else X
    outputs = [
        ca.densify(o) for o in (x_next, ref_step(t, ref), u_lead, ca.vec(d), U, ca.vec(at_limit))
    ]
    return ca.Function(
        "team_plant",
        [t, X, ref, u_f, P, r],
        outputs,
        ["t", "X", "ref", "u_f", "P", "r"],
        ["X_next", "ref_next", "u_leader", "d", "U", "at_limit"],
    )


def check_c_team(scenario: Scenario, models: TeamModels) -> None:
    """Refuse, in one line, a team the C backend does not run: it runs every team of this
    module (l-psi followers on a first-order model, l-l followers, both mixed: the l-l
    controller in a translation unit of its own, :mod:`runtime.c_backend`) in the paper's
    ideal sensing and links."""
    if team_layout(scenario).views_differ:
        raise FormationError(
            f"scenario {scenario.name!r}: [sensing] noise and non-ideal [communication] are "
            "simulated for models of order 2 only"
        )


def scheme_team_step_function(
    scenario: Scenario, cfg: ControllerConfig, models: TeamModels, *, integrate: bool = True
) -> ca.Function:
    """``team_step(t, X, ref, Theta, U_prev, V, H, P, x_d, r, e, arrive) -> <state>_next,
    logs``: the signature and log outputs of :func:`runtime.step.team_step_function` for any
    team (module docstring), in the paper's ideal sensing and communication (a team with
    ``[sensing]`` noise or a non-ideal link is refused): every follower sees the true
    states and its reference robots' inputs of the previous period (``U_prev``, used by
    ``ra-smc-ff``); ``V`` holds each follower's first reference robot's message."""
    lay = team_layout(scenario)
    if lay.views_differ:
        raise FormationError(
            f"scenario {scenario.name!r}: [sensing] noise and non-ideal [communication] are "
            "simulated for teams of l-psi followers on models of order 2; this team has l-l "
            "followers or a first-order model"
        )
    N, F, M, D = lay.n_robots, lay.n_followers, lay.n_rules, lay.history
    T = scenario.controller_period
    t, X = ca.MX.sym("t"), ca.MX.sym("X", 6, N)
    ref, Theta = ca.MX.sym("ref", 3), ca.MX.sym("Theta", M, 2 * F)
    U_prev, V = ca.MX.sym("U_prev", 2, N), ca.MX.sym("V", MESSAGE, F)
    H = ca.MX.sym("H", MESSAGE * N, D)
    P, x_d, r = ca.MX.sym("P", len(ROBOT_ROWS), N), ca.MX.sym("x_d", 2, F), ca.MX.sym("r")
    e, arrive = ca.MX.sym("e", 6, N), ca.MX.sym("arrive", F)
    q, dq = X[0:3, :], X[3:6, :]
    msg = ca.vertcat(X, U_prev)
    V_next = msg[:, list(lay.leader_index)]
    groups = _groups(scenario)
    outs: dict[str, dict[str, ca.MX]] = {}
    for scheme, fs in groups.items():
        fcfg = scenario.fuzzy if scheme == "l-psi" else scenario.fuzzy_ll
        try:
            ctrl = follower_step_function(models.of(scheme), T, cfg, fcfg)
        except ValueError as exc:
            raise FormationError(f"scenario {scenario.name!r}: {exc}") from None
        refs = _references(scenario, scheme, fs)
        n = len(fs)
        ks = [f + 1 for f in fs]
        res = ctrl.map(n)(
            _per_follower(q, refs, n), _per_follower(dq, refs, n), q[:, ks], dq[:, ks],
            x_d[:, fs], Theta[:, _theta_cols(fs)], r, _per_follower(U_prev, refs, n),
        )  # fmt: skip
        outs[scheme] = dict(zip(["u", "s", "d_hat", "Theta_next", "x"], res, strict=True))
    pick = {k: {sc: o[k] for sc, o in outs.items()} for k in ("u", "s", "d_hat", "x")}
    u_f = _reorder(pick["u"], groups, F, 1)
    s = _reorder(pick["s"], groups, F, 1)
    d_hat = _reorder(pick["d_hat"], groups, F, 1)
    x_rel = _reorder(pick["x"], groups, F, 1)
    theta_next = _reorder({k: o["Theta_next"] for k, o in outs.items()}, groups, F, 2)
    plant = scheme_team_plant_function(scenario, models, integrate=integrate)
    x_next, ref_next, u_lead, d, U, at_limit = plant(t, X, ref, u_f, P, r)
    theta_norm = theta_norm_function(M).map(2 * F)(theta_next)
    outputs = [
        ca.densify(o)
        for o in (
            x_next, ref_next, theta_next, U, V_next, H,
            x_rel[0, :].T, x_rel[1, :].T, ca.vec(s), ca.vec(u_f), d, ca.vec(d_hat),
            ca.vec(theta_norm), u_lead, ca.vec(X),
            x_rel[0, :].T, x_rel[1, :].T, ca.vec(X[:, 1:]), ca.vec(V_next), ca.vec(U), at_limit,
        )
    ]  # fmt: skip
    inputs = [t, X, ref, Theta, U_prev, V, H, P, x_d, r, e, arrive]
    names_in = ["t", *STATE, *CONSTANTS, *PER_PERIOD]
    names_out = [f"{n}_next" for n in STATE] + list(LOG_NAMES)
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
    :func:`runtime.outcome.first_bad` and, for l-l followers, ``l_jk <= r`` (:data:`CLOSE`)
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

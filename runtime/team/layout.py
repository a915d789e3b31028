"""The team step's data: its layout, state, constants and logs, and chunks of periods.

The step itself is built by :func:`runtime.team.step.team_step_function` for every team. Per
period ``T`` (eq. 16-21 per follower, then eq. 3 for every robot):

1. every robot's measured state ``X + e`` (``[sensing]``, :mod:`runtime.scenario.imperfections`)
   and its message ``[X + e; U_prev]``; every follower's view of its leader's message
   over the link (``[communication]``: delayed, lost messages held);
2. every follower's relative state, sliding surface, fuzzy estimate ``d_hat``,
   input ``u_k`` (eq. 20) with ``Theta_n``, and ``Theta_{n+1}`` (eq. 21), from what it
   sees — one mapped call per scheme of :func:`runtime.control.law.follower_step_function`;
3. the leader's input from its tracker (:mod:`runtime.control.leader`), the inputs bounded at
   the plant (``[actuators]``), the true ``d`` of eq. (8) for the log (generated
   ``uncertainty_d`` with the true Delta and pi);
4. the plant over ``T`` with the inputs held (:mod:`runtime.team.plant`), and the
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

from runtime.scenario.spec import Scenario
from runtime.team.log import row_counts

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
    second_index: tuple[int, ...] = ()

    @property
    def views(self) -> tuple[tuple[int, int], ...]:
        """``(follower, robot)`` of every message a follower holds (the columns of the team
        step's ``V``): each follower's leader, then each l-l follower's robot ``j``."""
        firsts = tuple(enumerate(self.leader_index))
        return firsts + tuple((f, j) for f, j in enumerate(self.second_index) if j >= 0)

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
        second_index=tuple(int(j) for j in scenario.second_leader_indices()),
    )


def robot_parameters(scenario: Scenario, delta: np.ndarray) -> np.ndarray:
    """``P`` (:data:`ROBOT_ROWS` x N): the robots' run-time parameters, leader first."""
    cols = []
    for j, (pi, act) in enumerate(zip(scenario.disturbances(), scenario.actuators(), strict=True)):
        cols.append([*delta[j], *pi.amplitude, pi.omega, pi.phase, *act.limit])
    return np.array(cols, dtype=float).T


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


def theta_norms(theta: ca.MX) -> ca.MX:
    """``||Theta_q||`` of every column of ``theta`` (M x C), a ``1 x C`` row: the sums of
    :func:`theta_norm_function` in its very order, as a few vector operations of CasADi's
    virtual machine instead of ``2 M`` scalar ones per column. With ``L`` lanes
    (:data:`NORM_LANES`, or ``M`` if fewer) and ``G = floor(M / L)``, the first ``G L``
    squares of a column reshaped ``L x G`` hold rule ``l + L g`` at ``(l, g)``; times a
    column of ones, ``mtimes`` adds them in ascending ``g`` from an exact zero (one
    product per entry, ``x 1 = x``; ``0 + x = x`` for a square); the ``M - G L`` last
    rules, each the last of its lane, are added to lanes ``0, 1, ...``; ``1_L^T`` times the
    lanes adds them in order 0, 1, ..., L - 1: the same bits (tested against
    :func:`theta_norm_function`)."""
    M, C = theta.shape
    if M == 1:  # CasADi simplifies the one rule's sqrt(theta * theta) to |theta|
        return ca.fabs(theta)
    lanes = min(NORM_LANES, M)
    G = M // lanes
    rest = M - G * lanes
    sq = theta * theta
    flat = ca.reshape(sq[: G * lanes, :] if rest else sq, lanes, G * C)
    ones = ca.Sparsity.triplet(G * C, C, list(range(G * C)), [i // G for i in range(G * C)])
    sums = ca.mtimes(flat, ca.MX(ca.DM(ones, 1.0)))  # L x C: column c sums its G groups
    if rest:
        sums = ca.vertcat(sums[:rest, :] + sq[G * lanes :, :], sums[rest:, :])
    return ca.sqrt(ca.mtimes(ca.MX(ca.DM.ones(1, lanes)), sums))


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
    holding its reference robots' initial states and ``U_prev = 0`` (the columns of
    :attr:`TeamLayout.views`), an empty delay line."""
    lay = team_layout(scenario)
    robots = [j for _, j in lay.views]
    held = np.vstack([X0[:, robots], np.zeros((2, len(robots)))])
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


#: Periods per block of :func:`chunk_function`: a chunk calls blocks of this many periods,
#: so building it makes about ``2 sqrt(K)`` symbolic calls instead of ``K`` (CasADi's cost
#: of one grows with the graph before it); the VM evaluates the same operations.
CHUNK_BLOCK = 10


def chunk_function(step: ca.Function, K: int, T: float, norms: bool = False) -> ca.Function:
    """``K`` periods of ``step`` unrolled: ``team_chunk(n0, S, C, W[w x K]) -> S_K, L[l x K]``.

    ``S`` is the step's state (:data:`STATE`) and ``C`` its constants
    (:data:`CONSTANTS`), packed (:func:`pack`); column ``k`` of ``W`` is period ``k``'s
    ``e`` (column-major) then ``arrive``; column ``k`` of ``L`` is the step's logs of
    period ``k`` (:data:`runtime.team.log.LOG_NAMES`, each in its rows, one after the other).
    ``n0`` is the index of the chunk's first period; period ``n`` starts at ``t = n * T``
    (the product, rounded once, exactly as the C backend computes it; ``n`` is a whole
    number, so the sums forming it are exact). ``norms`` adds ``||Theta_q||`` of every
    column of the period's ``Theta_{n+1}`` (:func:`theta_norms`, follower-major) to each
    column of ``L``, after the logs: the log's ``theta_norm`` of a step that does not
    compute it (:func:`runtime.sim.channels.split_rows`). ``S`` and ``C`` are unpacked
    once per chunk and ``S_K`` packed once: between periods the state's parts pass from
    one call of ``step`` to the next as they are (no copy of Theta per period). The
    periods are called in blocks of :data:`CHUNK_BLOCK` (:func:`_block_function`).
    """
    S = ca.MX.sym("S", sum(step.numel_in(n) for n in STATE))
    C = ca.MX.sym("C", sum(step.numel_in(n) for n in CONSTANTS))
    w = sum(step.numel_in(n) for n in PER_PERIOD)
    # one period: the state's parts in and out as they are, the constants and the period's
    # inputs packed, the log column (and the norms) stacked; the step's graph inlined (no
    # copy of Theta into and out of a call)
    parts = [ca.MX.sym(n, step.sparsity_in(n)) for n in STATE]
    t, Ck, Wk = ca.MX.sym("t"), ca.MX.sym("C", C.numel()), ca.MX.sym("W", w)
    res = step.call({"t": t} | dict(zip(STATE, parts, strict=True)) | _split(Ck, step, CONSTANTS)
                    | _split(Wk, step, PER_PERIOD), True, False)  # fmt: skip
    after = [res[f"{n}_next"] for n in STATE]
    column = [ca.vec(res[n]) for n in step.name_out()[len(STATE) :]]
    if norms:
        column.append(ca.vec(theta_norms(after[STATE.index("Theta")])))
    period = ca.Function("team_period", [t, *parts, Ck, Wk], [*after, ca.vertcat(*column)])
    n0, W = ca.MX.sym("n0"), ca.MX.sym("W", w, K)
    cur = list(_split(S, step, STATE).values())
    logs = []
    blocks: dict[int, ca.Function] = {}
    for first in range(0, K, CHUNK_BLOCK):
        size = min(CHUNK_BLOCK, K - first)
        if size not in blocks:
            blocks[size] = _block_function(period, size, T)
        out = blocks[size](n0 + first, *cur, C, W[:, first : first + size])
        cur = list(out[:-1])
        logs.append(out[-1])
    S_K = ca.vertcat(*(ca.vec(p) for p in cur))
    return ca.Function(
        f"team_chunk_{K}", [n0, S, C, W], [S_K, ca.horzcat(*logs)],
        ["n0", "S", "C", "W"], ["S_K", "L"],
    )  # fmt: skip


def _block_function(period: ca.Function, B: int, T: float) -> ca.Function:
    """``B`` calls of ``period`` (:func:`chunk_function`'s), one after the other:
    ``(n0, *state parts, C, W[w x B]) -> *state parts, L[l x B]``, period ``k`` at
    ``t = (n0 + k) T``."""
    n_parts = period.n_out() - 1
    parts = [ca.MX.sym(f"s{i}", period.sparsity_in(1 + i)) for i in range(n_parts)]
    n0 = ca.MX.sym("n0")
    C = ca.MX.sym("C", period.sparsity_in(1 + n_parts))
    W = ca.MX.sym("W", period.size1_in(2 + n_parts), B)
    cur, logs = parts, []
    for k in range(B):
        out = period((n0 + k) * T, *cur, C, W[:, k])
        cur = list(out[:-1])
        logs.append(out[-1])
    return ca.Function(f"team_block_{B}", [n0, *parts, C, W], [*cur, ca.horzcat(*logs)])

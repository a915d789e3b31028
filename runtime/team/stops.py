"""How a run ends early: the stop checks of every backend and the stop record.

A run stops, keeping the log of the periods before, at the first controller period
where a follower reaches ``l <= r`` (G is singular there, Remark 4; the exported
``fsmc_step`` returns ``FSMC_ERR_TOO_CLOSE``; the true ``l``, whatever the follower
sees), where a follower's controller refuses because the ``l`` it computed from what it
sees (noise, a delayed or lost message) is ``<= r`` (:data:`SEEN_CLOSE`), or where a
logged value is not finite (naming the follower when its values alone are the non-finite
ones), or where a robot's speed ``sqrt(xdot^2 + ydot^2)`` at the start of the period exceeds the
scenario's ``speed_limit`` (:data:`SPEED`, naming the robot), or at Ctrl-C
(:data:`INTERRUPTED`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.scenario.spec import Scenario

#: A follower reached ``l <= r``.
CLOSE = "close"
#: A follower's controller saw ``l <= r`` (the true ``l`` is larger).
SEEN_CLOSE = "seen-close"
#: A logged value is not finite.
NONFINITE = "nonfinite"
#: A robot is faster than the scenario's ``speed_limit``.
SPEED = "speed"
#: An l-l follower's castor came near the line of its two reference robots (its G is
#: singular there, ``|sin gamma_k| < SIN_GAMMA_MIN``: :mod:`runtime.control.ll_scheme`).
SINGULAR = "singular"
#: The kinds of stop, ranked: when two happen in one period, the first wins (``fsmc_step``
#: refuses ``l <= r`` before it computes G^-1 or u, and the C backend's loop,
#: ``formation_sim_run``, reports it before any other refusal: tests/c/test_fsmc_contract.py;
#: the loop checks the speeds last, after the plant's values are known finite).
STOP_KINDS: tuple[str, ...] = (CLOSE, SEEN_CLOSE, NONFINITE, SPEED)
#: The stop reason of a run ended by Ctrl-C.
INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class Stop:
    """Why a run ended early."""

    reason: str
    time: float
    follower: int | None  # the paper's robot number, when one follower is the cause

    def to_json(self) -> dict:
        return {"reason": self.reason, "time": self.time, "follower": self.follower}


@dataclass(frozen=True)
class Problem:
    """Where a run went wrong: period index, :data:`CLOSE`, :data:`NONFINITE`,
    :data:`SPEED` or :data:`INTERRUPTED`, follower index (for :data:`SPEED` the robot
    index, 0 the leader), and the offending ``l`` or speed."""

    period: int
    kind: str
    follower: int | None
    l_value: float | None = None
    speed: float | None = None
    sin_gamma: float | None = None  # for SINGULAR


def stop_of(problem: Problem, scenario: Scenario) -> Stop:
    t_bad = problem.period * scenario.controller_period
    if problem.kind == CLOSE:
        assert problem.follower is not None  # a close stop names its follower
        fid = scenario.followers[problem.follower].id
        return Stop(
            f"follower {fid}: l = {problem.l_value:.4g} m <= r = {scenario.radius} m, "
            "G is singular there (Remark 4)",
            t_bad,
            fid,
        )
    if problem.kind == SEEN_CLOSE:
        assert problem.follower is not None
        fid = scenario.followers[problem.follower].id
        return Stop(
            f"follower {fid}: its controller saw l = {problem.l_value:.4g} m <= r = "
            f"{scenario.radius} m (sensing or communication) and refused",
            t_bad,
            fid,
        )
    if problem.kind == SPEED:
        robot = problem.follower  # for a speed stop: the robot's index, the leader 0
        assert robot is not None
        rid = scenario.robot_ids[robot]
        role = "the leader" if robot == 0 else "a follower"
        return Stop(
            f"robot {rid} ({role}): speed {problem.speed:.4g} m/s > speed_limit = "
            f"{scenario.speed_limit:g} m/s",
            t_bad,
            rid if robot > 0 else None,
        )
    if problem.kind == SINGULAR:
        assert problem.follower is not None
        fid = scenario.followers[problem.follower].id
        return Stop(
            f"follower {fid}: sin(gamma) = {problem.sin_gamma:.3g}, its castor is almost "
            "collinear with its two reference robots: the l-l G is singular there (det G = "
            "r sin(gamma), Remark 4 for l-l)",
            t_bad,
            fid,
        )
    if problem.kind == INTERRUPTED:
        return Stop(INTERRUPTED, t_bad, None)
    if problem.follower is not None:
        fid = scenario.followers[problem.follower].id
        return Stop(f"follower {fid}: non-finite state or control", t_bad, fid)
    return Stop("non-finite state or control", t_bad, None)


def speeds(x_rows: np.ndarray) -> np.ndarray:
    """``sqrt(xdot^2 + ydot^2)`` per robot of ``X_log`` rows ``(6 N, K) -> (N, K)``,
    computed as the C loop computes it (``sqrt(a * a + b * b)``, not ``hypot``)."""
    xd, yd = x_rows[3::6], x_rows[4::6]
    return np.sqrt(xd * xd + yd * yd)


def first_bad(
    rows: dict[str, np.ndarray], radius: float, speed_limit: float | None = None
) -> tuple[int, str, int | None] | None:
    """First period (index in the chunk) with ``l <= r``, a non-finite value or (with a
    ``speed_limit``) a robot faster than it, its kind (ties ranked by :data:`STOP_KINDS`)
    and, for :data:`CLOSE`, the first such follower, for :data:`SPEED` the first such
    robot (index, 0 the leader)."""
    K = rows["l"].shape[1]
    finite = np.ones(K, dtype=bool)
    for arr in rows.values():
        finite &= np.all(np.isfinite(arr), axis=0)
    close = np.any(rows["l"] <= radius, axis=0)
    seen = np.any(rows.get("l_seen", rows["l"]) <= radius, axis=0)
    first = {
        CLOSE: int(np.argmax(close)) if close.any() else K,
        SEEN_CLOSE: int(np.argmax(seen)) if seen.any() else K,
        NONFINITE: int(np.argmin(finite)) if not finite.all() else K,
        SPEED: K,
    }
    if speed_limit is not None:
        fast = speeds(rows["X_log"]) > speed_limit
        if fast.any():
            first[SPEED] = int(np.argmax(np.any(fast, axis=0)))
    kind = min(STOP_KINDS, key=lambda k: (first[k], STOP_KINDS.index(k)))
    if first[kind] == K:
        return None
    if kind in (CLOSE, SEEN_CLOSE):
        name = "l" if kind == CLOSE else "l_seen"
        return first[kind], kind, int(np.argmax(rows[name][:, first[kind]] <= radius))
    if kind == SPEED:
        return first[kind], SPEED, int(np.argmax(fast[:, first[kind]]))
    return first[kind], NONFINITE, _culprit(rows, first[kind])


_PER_ROBOT = ("X_log", "u_plant", "at_limit")


def _culprit(rows: dict[str, np.ndarray], j: int) -> int | None:
    """The follower (index) whose values alone are non-finite in period ``j`` of the
    chunk, if the leader's are finite; else None. Rows per follower f: ``l``, ``psi``
    (row f), ``s``, ``u``, ``d``, ``d_hat``, ``theta_norm`` (rows 2f, 2f+1), the seen
    values; per robot (f + 1): ``X_log``, ``u_plant``, ``at_limit``."""
    F = rows["l"].shape[0]
    bad = np.zeros(F, dtype=bool)
    for name, arr in rows.items():
        col = ~np.isfinite(arr[:, j])
        if name in _PER_ROBOT:
            per = col.reshape(F + 1, -1).any(axis=1)
            if per[0]:
                return None
            bad |= per[1:]
        elif name == "u_leader":
            if col.any():
                return None
        else:
            bad |= col.reshape(F, -1).any(axis=1)
    hits = np.flatnonzero(bad)
    return int(hits[0]) if hits.size == 1 else None

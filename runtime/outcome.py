"""How a run ends early: the stop checks of every backend and the stop record.

A run stops, keeping the log of the periods before, at the first controller period
where a follower reaches ``l <= r`` (G is singular there, Remark 4; the exported
``fsmc_step`` returns ``FSMC_ERR_TOO_CLOSE``) or where a logged value is not finite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.scenario import Scenario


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
    """Where a run went wrong: period index, ``"close"`` or ``"nonfinite"``, follower index."""

    period: int
    kind: str
    follower: int | None
    l_value: float | None = None


def stop_of(problem: Problem, scenario: Scenario) -> Stop:
    t_bad = problem.period * scenario.controller_period
    if problem.kind == "close":
        assert problem.follower is not None, "a 'close' problem names its follower"
        fid = scenario.followers[problem.follower].id
        return Stop(
            f"follower {fid}: l = {problem.l_value:.4g} m <= r = {scenario.radius} m, "
            "G is singular there (Remark 4)", t_bad, fid,
        )
    return Stop("non-finite state or control", t_bad, None)


def first_bad(rows: dict[str, np.ndarray], radius: float) -> tuple[int, str, int | None] | None:
    """First period (index in the chunk) with a non-finite value or ``l <= r``."""
    K = rows["l"].shape[1]
    finite = np.ones(K, dtype=bool)
    for arr in rows.values():
        finite &= np.all(np.isfinite(arr), axis=0)
    close = np.any(rows["l"] <= radius, axis=0)  # the controller refuses l <= r first
    bad_nf = int(np.argmin(finite)) if not finite.all() else K
    bad_close = int(np.argmax(close)) if close.any() else K
    if bad_nf == K and bad_close == K:
        return None
    if bad_close <= bad_nf:
        f = int(np.argmax(rows["l"][:, bad_close] <= radius))
        return bad_close, "close", f
    return bad_nf, "nonfinite", None

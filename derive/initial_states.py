"""The initial formation states of §4.1-4.3, recomputed from the printed poses.

Each follower's ``x^0 = [l, psi]`` is computed with eq. (4)-(6) (atan2 for
eq. 6) twice: with the model's castor offset (eq. 4: the paper's ``r`` = 0.05 m,
or the model file's number) and centre to centre (offset 0). As a diagnostic, a
third reading uses eq. (6) literally (``arctan`` of the quotient, centre to centre).
Angles are compared modulo 2 pi, everything to :data:`TOLERANCE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from derive.paper import PRINTED_INITIAL_STATES, ROBOT_RADIUS, PrintedInitialState
from runtime.base.angles import wrap_angle

TOLERANCE = 1e-3


@dataclass(frozen=True)
class InitialStateCheck:
    """One follower's printed initial state beside the recomputed ones."""

    scenario: str
    section: str
    follower: int
    paper: tuple[float, float]
    computed_castor: tuple[float, float]
    computed_centre: tuple[float, float]
    computed_centre_arctan: tuple[float, float]
    matches: tuple[str, ...]  # conventions that reproduce the printed state
    castor_offset: float = ROBOT_RADIUS  # [m], of the "castor" reading

    def to_json(self) -> dict:
        return {
            "scenario": self.scenario,
            "section": self.section,
            "follower": self.follower,
            "paper": list(self.paper),
            "computed_castor": list(self.computed_castor),
            "computed_centre": list(self.computed_centre),
            "computed_centre_arctan": list(self.computed_centre_arctan),
            "matches": list(self.matches),
            "castor_offset": self.castor_offset,
        }


def relative_state(
    leader: tuple[float, float, float],
    follower: tuple[float, float, float],
    offset: float,
    quadrant_aware: bool = True,
) -> tuple[float, float]:
    """``[l_ik, psi_ik]`` by eq. (4)-(6); ``quadrant_aware=False`` uses arctan as printed."""
    xi, yi, thi = leader
    xk, yk, thk = follower
    ex = xi - (xk + offset * math.cos(thk))
    ey = yi - (yk + offset * math.sin(thk))
    l_ik = math.hypot(ex, ey)
    if quadrant_aware:
        zeta = math.atan2(ey, ex)
    else:
        zeta = math.atan(ey / ex) if ex != 0 else math.copysign(math.pi / 2, ey)
    return l_ik, float(wrap_angle(math.pi + zeta - thi))


def _same(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return abs(a[0] - b[0]) <= TOLERANCE and abs(float(wrap_angle(a[1] - b[1]))) <= TOLERANCE


def check_one(p: PrintedInitialState, offset: float = ROBOT_RADIUS) -> InitialStateCheck:
    """Recompute one printed initial state under each convention, the castor at ``offset``
    [m] from the follower's centre."""
    castor = relative_state(p.leader_pose, p.follower_pose, offset)
    centre = relative_state(p.leader_pose, p.follower_pose, 0.0)
    arctan = relative_state(p.leader_pose, p.follower_pose, 0.0, quadrant_aware=False)
    matches = tuple(
        name
        for name, val in (("castor", castor), ("centre", centre), ("centre-arctan", arctan))
        if _same(val, p.printed)
    )
    return InitialStateCheck(
        p.scenario, p.section, p.follower, p.printed, castor, centre, arctan, matches, offset
    )


def castor_offset_of(castor_offset: float | None) -> float:
    """The castor offset [m] of a model file's ``castor_offset`` (None: the paper's ``r``,
    the robots' radius of §4)."""
    return ROBOT_RADIUS if castor_offset is None else float(castor_offset)


def check_all(offset: float = ROBOT_RADIUS) -> list[InitialStateCheck]:
    """Every printed initial state of §4, the castor reading at ``offset`` [m]."""
    return [check_one(p, offset) for p in PRINTED_INITIAL_STATES]

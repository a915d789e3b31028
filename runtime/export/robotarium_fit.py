"""Does a scenario fit the Robotarium? Its limits checked, the experiment's setup made.

:func:`robotarium_setup` refuses, in one :class:`~runtime.base.errors.FormationError`
naming the limit and the value (exit code 2), a scenario the testbed cannot run:

- the leader's reference (eq. 1) faster than ``MAX_LINEAR`` or over ``WHEEL_FRACTION`` of
  the wheel limit ``|v| + BASE_LENGTH / 2 |w| <= MAX_LINEAR`` at any time of the run;
- a controller period other than the testbed's ``TIME_STEP`` (the gains are the
  scenario's, tuned for its period: docs/robotarium.md);
- a model that is not of order 1: the testbed takes velocity commands, and the
  first-order law (docs/kinematic.md, K1-K3) is the exact model of what it integrates;
  a follower of the l-l scheme (no first-order l-l model ships);
- more than ``MAX_ROBOTS`` robots, a start pose outside the arena shrunk by
  ``ARENA_MARGIN`` or two start centres within ``ROBOT_DIAMETER``;
- the formation (each follower's castor at ``[l^d, psi^d]`` from its leader along the
  leader's Euler path) leaving the arena shrunk by ``ARENA_MARGIN``, two of its robots'
  centres within 1.5 ``ROBOT_DIAMETER``, or a follower whose formation speed plus the
  leader's turn needs over ``WHEEL_FRACTION`` of its wheel limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.base.errors import FormationError
from runtime.export import robotarium_loop as lim
from runtime.scenario.spec import Scenario

#: Formation spacing asked for, in robot diameters (centres; the collision is at 1).
SPACING = 1.5


@dataclass(frozen=True)
class RobotariumSetup:
    """What the experiment runs: the robots' start poses ``(3, N)`` (leader first), the
    leader's ``v(t)``, ``w(t)`` as ``(offset, amplitude, omega, phase)``, per follower its
    leader's index and ``[l^d, psi^d]``, the number of testbed steps."""

    scenario: Scenario
    poses: np.ndarray
    leader_v: tuple[float, float, float, float]
    leader_w: tuple[float, float, float, float]
    leaders: tuple[int, ...]
    desired: tuple[tuple[float, float], ...]
    steps: int

    @property
    def n_robots(self) -> int:
        return int(self.poses.shape[1])


def _refuse(scenario: Scenario, limit: str, value: str) -> FormationError:
    return FormationError(
        f"scenario {scenario.name!r} does not fit the Robotarium: {limit}: {value}"
    )


def leader_commands(sc: Scenario, steps: int) -> np.ndarray:
    """The leader's ``[v, w]`` at every testbed step ``n T`` (``(2, steps)``)."""
    t = np.arange(steps) * lim.TIME_STEP
    ref = sc.leader.reference
    v = np.asarray(ref.v.value(t), dtype=float) * np.ones_like(t)
    w = np.asarray(ref.w.value(t), dtype=float) * np.ones_like(t)
    return np.vstack([v, w])


def leader_path(pose0: np.ndarray, commands: np.ndarray) -> np.ndarray:
    """The leader's poses ``(3, steps + 1)`` under ``commands``, by the testbed's Euler step."""
    poses = np.empty((3, commands.shape[1] + 1))
    poses[:, 0] = pose0
    for n in range(commands.shape[1]):
        x, y, th = poses[:, n]
        v, w = commands[:, n]
        poses[:, n + 1] = [
            x + lim.TIME_STEP * math.cos(th) * v,
            y + lim.TIME_STEP * math.sin(th) * v,
            th + lim.TIME_STEP * w,
        ]
    return poses


def _inside(p: np.ndarray) -> np.ndarray:
    x0, x1, y0, y1 = lim.ARENA
    m = lim.ARENA_MARGIN
    return (p[0] >= x0 + m) & (p[0] <= x1 - m) & (p[1] >= y0 + m) & (p[1] <= y1 - m)


def robotarium_setup(sc: Scenario, *, order: int) -> RobotariumSetup:
    """The experiment of ``sc`` (its model of order ``order``), or the refusal naming the
    first limit it breaks (module docstring)."""
    steps = max(int(round(sc.duration / lim.TIME_STEP)), 1)
    cmd = leader_commands(sc, steps)
    v_max = float(np.max(np.abs(cmd[0])))
    if v_max > lim.MAX_LINEAR:
        raise _refuse(
            sc, f"linear speed |v| <= {lim.MAX_LINEAR} m/s", f"the leader's v reaches {v_max:g} m/s"
        )
    load = float(np.max(lim.wheel_load(cmd)))
    if load > lim.WHEEL_FRACTION:
        raise _refuse(
            sc,
            f"wheel speed |v| + {lim.BASE_LENGTH / 2:g} |w| <= "
            f"{lim.WHEEL_FRACTION * lim.MAX_LINEAR:g} m/s ({lim.WHEEL_FRACTION:g} of the limit)",
            f"the leader needs {load * lim.MAX_LINEAR:.4g} m/s",
        )
    if not math.isclose(sc.controller_period, lim.TIME_STEP, rel_tol=1e-12):
        raise _refuse(
            sc,
            f"controller period = the testbed's step {lim.TIME_STEP} s",
            f"controller_period = {sc.controller_period:g} s",
        )
    if order != 1:
        raise _refuse(
            sc,
            'velocity commands (a first-order model, e.g. model = "kinematic")',
            f"model {sc.model!r} is of order {order}",
        )
    ll = [f.id for f in sc.followers if f.leader_j is not None]
    if ll:
        raise _refuse(sc, "l-psi followers (no first-order l-l model)", f"robot {ll[0]} is l-l")
    n = 1 + len(sc.followers)
    if n > lim.MAX_ROBOTS:
        raise _refuse(sc, f"at most {lim.MAX_ROBOTS} robots", f"{n} robots")
    poses = sc.initial_poses().T.copy()
    out = np.flatnonzero(~_inside(poses))
    if out.size:
        rid = sc.robot_ids[int(out[0])]
        raise _refuse(
            sc,
            f"start inside the arena {lim.ARENA} m less {lim.ARENA_MARGIN} m",
            f"robot {rid} starts at ({poses[0, out[0]]:g}, {poses[1, out[0]]:g})",
        )
    _check_spacing(sc, poses[:2], lim.ROBOT_DIAMETER, "start")
    path = leader_path(poses[:, 0], cmd)
    _check_formation(sc, path, cmd)
    return RobotariumSetup(
        sc,
        poses,
        _signal(sc.leader.reference.v),
        _signal(sc.leader.reference.w),
        tuple(int(i) for i in sc.leader_indices()),
        tuple((float(f.desired[0]), float(f.desired[1])) for f in sc.followers),
        steps,
    )


def _signal(s: object) -> tuple[float, float, float, float]:
    return (
        float(s.offset),  # type: ignore[attr-defined]
        float(s.amplitude),  # type: ignore[attr-defined]
        float(s.omega),  # type: ignore[attr-defined]
        float(s.phase),  # type: ignore[attr-defined]
    )


def _check_spacing(sc: Scenario, xy: np.ndarray, distance: float, what: str) -> None:
    """Refuse when two centres of ``xy`` (``(2, N)`` or ``(2, N, K)``) come within ``distance``."""
    n = xy.shape[1]
    for a in range(n):
        for b in range(a + 1, n):
            d = float(np.min(np.hypot(xy[0, a] - xy[0, b], xy[1, a] - xy[1, b])))
            if d <= distance:
                ids = sc.robot_ids
                raise _refuse(
                    sc,
                    f"{what} centres more than {distance:g} m apart",
                    f"robots {ids[a]} and {ids[b]} come within {d:.4g} m",
                )


def _check_formation(sc: Scenario, path: np.ndarray, cmd: np.ndarray) -> None:
    """The formation along the leader's path: arena, spacing, followers' wheel load."""
    k = path.shape[1]
    centres = np.empty((3, 1 + len(sc.followers), k))
    centres[:, 0] = path
    r = sc.radius
    lead = sc.leader_indices()
    for j, f in enumerate(sc.followers):
        ref = centres[:, int(lead[j])]
        phi = ref[2] + f.desired[1]
        castor = ref[:2] + f.desired[0] * np.vstack([np.cos(phi), np.sin(phi)])
        centres[:2, j + 1] = castor - r * np.vstack([np.cos(ref[2]), np.sin(ref[2])])
        centres[2, j + 1] = ref[2]
    for j in range(centres.shape[1]):
        bad = np.flatnonzero(~_inside(centres[:, j]))
        if bad.size:
            p = centres[:2, j, bad[0]]
            raise _refuse(
                sc,
                f"the formation inside the arena {lim.ARENA} m less {lim.ARENA_MARGIN} m",
                f"robot {sc.robot_ids[j]} reaches ({p[0]:.3g}, {p[1]:.3g}) at "
                f"t = {bad[0] * lim.TIME_STEP:.3g} s",
            )
    _check_spacing(sc, centres[:2], SPACING * lim.ROBOT_DIAMETER, "formation")
    vel = np.diff(centres[:2], axis=2) / lim.TIME_STEP
    speed = np.hypot(vel[0], vel[1])
    load = (speed + 0.5 * lim.BASE_LENGTH * np.abs(cmd[1])[None, :]) / lim.MAX_LINEAR
    j, n = (int(v) for v in np.unravel_index(int(np.argmax(load)), load.shape))
    if load[j, n] > lim.WHEEL_FRACTION:
        raise _refuse(
            sc,
            f"wheel speed |v| + {lim.BASE_LENGTH / 2:g} |w| <= "
            f"{lim.WHEEL_FRACTION * lim.MAX_LINEAR:g} m/s in formation",
            f"robot {sc.robot_ids[j]} needs {load[j, n] * lim.MAX_LINEAR:.4g} m/s",
        )

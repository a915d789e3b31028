"""One Robotarium experiment's loop: the testbed's limits, the command filter, the record.

NumPy only: ``formation export-robotarium`` copies this file into the experiment as
``formation_loop.py``, and the Robotarium plant's driver (:mod:`runtime.sim.plants.robotarium`)
imports it, so the experiment and ``formation simulate --plant robotarium`` compute, filter
and record the commands with the same code (:class:`FormationLoop`).

The testbed's rules (read from the simulator's ``rps/robotarium_abc.py`` and
``rps/robotarium.py``): poses step by explicit Euler of the unicycle (eq. 1) every
``TIME_STEP``; the arena is ``x in [-1.6, 1.6]``, ``y in [-1, 1]`` m; each wheel turns at
most ``MAX_LINEAR / WHEEL_RADIUS`` rad/s, so ``|v| + BASE_LENGTH / 2 |w| <= MAX_LINEAR``;
two centres within ``ROBOT_DIAMETER`` count as a collision.

:func:`limit_commands` takes the team's commands ``U`` (``2 x N``: ``[v; w]`` per robot)
and poses (``3 x N``) and returns them filtered, in this order:

1. **wheels**: a robot whose wheel speed would exceed ``WHEEL_FRACTION`` of the limit has
   ``[v, w]`` scaled down by one factor (its path's curvature is kept);
2. **arena**: a robot whose next Euler position would leave the arena shrunk by
   ``ARENA_MARGIN`` while moving outwards has ``v = 0`` (it may still turn).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

TIME_STEP = 0.033
#: x_min, x_max, y_min, y_max [m]
ARENA = (-1.6, 1.6, -1.0, 1.0)
MAX_LINEAR = 0.2
WHEEL_RADIUS = 0.016
BASE_LENGTH = 0.105
MAX_WHEEL = MAX_LINEAR / WHEEL_RADIUS
ROBOT_DIAMETER = 0.11
MAX_ROBOTS = 50
#: the share of the wheel limit the filter allows (a margin against the testbed's rounding)
WHEEL_FRACTION = 0.95
#: how far inside the arena's edge a centre is kept [m] (a robot's radius and a margin)
ARENA_MARGIN = 0.08
#: a barrier certificate's output that differs from its input by more than this in ``v``
#: [m/s] or ``w`` [rad/s] counts as a changed command (its QP is solved to a loose tolerance)
BARRIER_TOLERANCE = 1e-3


def wheel_load(U: np.ndarray) -> np.ndarray:
    """``(|v| + BASE_LENGTH / 2 |w|) / MAX_LINEAR`` per robot: 1 at the wheel limit."""
    U = np.asarray(U, dtype=float)
    return (np.abs(U[0]) + 0.5 * BASE_LENGTH * np.abs(U[1])) / MAX_LINEAR


def limit_wheels(U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``U`` with every robot above ``WHEEL_FRACTION`` of the wheel limit scaled onto it,
    and the mask of the robots changed."""
    U = np.array(U, dtype=float)
    load = wheel_load(U)
    over = load > WHEEL_FRACTION
    U[:, over] *= WHEEL_FRACTION / load[over]
    return U, over


def guard_arena(U: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``U`` with ``v = 0`` for every robot whose next Euler position would leave the arena
    shrunk by ``ARENA_MARGIN`` while moving outwards, and the mask of those robots."""
    U = np.array(U, dtype=float)
    poses = np.asarray(poses, dtype=float)
    x, y, th = poses[0], poses[1], poses[2]
    vx, vy = U[0] * np.cos(th), U[0] * np.sin(th)
    nx, ny = x + TIME_STEP * vx, y + TIME_STEP * vy
    x0, x1, y0, y1 = ARENA
    m = ARENA_MARGIN
    out = (
        ((nx < x0 + m) & (vx < 0))
        | ((nx > x1 - m) & (vx > 0))
        | ((ny < y0 + m) & (vy < 0))
        | ((ny > y1 - m) & (vy > 0))
    )
    U[0, out] = 0.0
    return U, out


def limit_commands(U: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The commands the testbed accepts: :func:`limit_wheels`, then :func:`guard_arena`;
    returns ``U`` and the masks ``(wheels, arena)`` of the robots each step changed."""
    U, wheels = limit_wheels(U)
    U, arena = guard_arena(U, poses)
    return U, wheels, arena


def wrap(a: float) -> float:
    """``a`` wrapped to ``(-pi, pi]``."""
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


def signal(spec: Sequence[float], t: float) -> float:
    """``offset + amplitude sin(omega t + phase)``, ``spec = (offset, amplitude, omega, phase)``."""
    offset, amplitude, omega, phase = spec
    return float(offset + amplitude * np.sin(omega * t + phase))


class FormationLoop:
    """The team's commands, one testbed step at a time, and their record.

    ``controllers[k]`` is follower ``k``'s controller (``step(leader, follower, desired,
    leader_input)`` giving ``code`` and ``u``: the exported module's ``Controller``), robot
    ``k + 1`` in the poses; ``leaders[k]`` the index of its leader; ``desired[k]`` its
    ``[l^d, psi^d]``; ``leader_v``, ``leader_w`` the leader's (robot 0) reference velocities
    (:func:`signal`); ``relative(q_i, q_k)`` the relative ``(l, psi)`` (eq. 4-6) for the
    record; ``barrier(U, poses)``, when given, the Robotarium's barrier certificate.

    Each step (:meth:`commands`): the leader's reference ``[v, w]``; each follower's
    controller on the measured poses (a refused step, code != 0, stops that robot for the
    step); the barrier certificate on the followers' commands (the leader keeps its
    reference, the formation's path); :func:`limit_commands`. The commands the controllers
    asked for, those sent, the codes, ``e_l = l - l^d``, ``e_psi = wrap(psi - psi^d)`` and
    which robots the barrier, the wheel limit and the arena guard changed are recorded."""

    def __init__(
        self,
        controllers: Sequence[Any],
        leaders: Sequence[int],
        desired: Any,
        leader_v: Sequence[float],
        leader_w: Sequence[float],
        relative: Callable[[np.ndarray, np.ndarray], tuple[float, float]],
        steps: int,
        barrier: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.controllers = list(controllers)
        self.leaders = [int(i) for i in leaders]
        self.desired = np.asarray(desired, dtype=float).reshape(len(self.controllers), 2)
        self.leader_v, self.leader_w = leader_v, leader_w
        self.relative = relative
        self.barrier = barrier
        self.steps = int(steps)
        n, f = len(self.controllers) + 1, len(self.controllers)
        self.rec = {
            "t": np.arange(self.steps) * TIME_STEP,
            "poses": np.full((self.steps, 3, n), np.nan),
            "u_controller": np.full((self.steps, 2, n), np.nan),
            "u_sent": np.full((self.steps, 2, n), np.nan),
            "codes": np.zeros((self.steps, f), dtype=np.int64),
            "e_l": np.full((self.steps, f), np.nan),
            "e_psi": np.full((self.steps, f), np.nan),
            "barrier_changed": np.zeros((self.steps, n), dtype=bool),
            "wheel_limited": np.zeros((self.steps, n), dtype=bool),
            "arena_limited": np.zeros((self.steps, n), dtype=bool),
        }

    def commands(self, n: int, poses: np.ndarray) -> np.ndarray:
        """The commands ``(2, N)`` to send at step ``n`` for the measured ``poses`` (3 x N)."""
        poses = np.array(poses, dtype=float)
        t = n * TIME_STEP
        U = np.zeros((2, poses.shape[1]))
        U[:, 0] = [signal(self.leader_v, t), signal(self.leader_w, t)]
        rec = self.rec
        for k, ctrl in enumerate(self.controllers):
            i = self.leaders[k]
            res = ctrl.step(poses[:, i], poses[:, k + 1], self.desired[k], U[:, i])
            rec["codes"][n, k] = res.code
            if res.code == 0:
                U[:, k + 1] = res.u
            ell, psi = self.relative(poses[:, i], poses[:, k + 1])
            rec["e_l"][n, k] = ell - self.desired[k, 0]
            rec["e_psi"][n, k] = wrap(psi - self.desired[k, 1])
        rec["poses"][n] = poses
        rec["u_controller"][n] = U
        if self.barrier is not None:
            B = np.asarray(self.barrier(U.copy(), poses.copy()), dtype=float)
            B[:, 0] = U[:, 0]  # the leader keeps its reference: the formation's path
            rec["barrier_changed"][n] = np.any(np.abs(B - U) > BARRIER_TOLERANCE, axis=0)
            U = B
        U, wheels, arena = limit_commands(U, poses)
        rec["wheel_limited"][n], rec["arena_limited"][n] = wheels, arena
        rec["u_sent"][n] = U
        return U

    def summary(self) -> list[str]:
        """How often each filter changed a command and the controllers refused, in lines."""
        rec, steps = self.rec, max(self.steps, 1)
        lines = []
        for key, what in (
            ("barrier_changed", "the barrier certificate changed"),
            ("wheel_limited", "the wheel limit scaled"),
            ("arena_limited", "the arena guard stopped"),
        ):
            hit = int(np.count_nonzero(np.any(rec[key], axis=1)))
            lines.append(
                f"{what} a command in {hit} of {steps} steps ({100.0 * hit / steps:.1f} %)"
            )
        refused = int(np.count_nonzero(rec["codes"]))
        lines.append(f"the controllers refused {refused} follower steps")
        half = self.steps // 2
        rms = np.sqrt(np.nanmean(rec["e_l"][half:] ** 2, axis=0))
        lines.append("RMS e_l over the second half [m]: " + ", ".join(f"{v:.6f}" for v in rms))
        return lines

    def save(self, path: Any, **meta: Any) -> None:
        """The record as an NPZ file (the arrays of the loop and ``meta``)."""
        arrays: dict[str, Any] = {"desired": self.desired, "leaders": np.asarray(self.leaders)}
        arrays.update(self.rec)
        arrays.update({k: np.asarray(v) for k, v in meta.items()})
        np.savez(path, **arrays)

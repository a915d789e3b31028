"""The simulation log: one run of one controller, one sample per logged controller period.

:class:`SimulationLog` is what :func:`runtime.sim.simulate.simulate` returns in
``Run.log`` and what :mod:`runtime.results.metrics`, :mod:`runtime.results.figures` and
:mod:`runtime.results.write` read. It is built from the backends' row buffers
(:func:`row_buffers`, :meth:`SimulationLog.from_rows`) and stored as one NPZ file
per run (:meth:`SimulationLog.to_npz`, :meth:`SimulationLog.from_npz`): one
``numpy.load``-able entry per field, named after it, strings and ``radius`` as
0-d arrays, nothing pickled.

Row buffers. Both backends write, per logged period, the columns of the team step
(:func:`runtime.team.step.team_step_function`) into ``(rows, n)`` arrays, one per name of
:data:`LOG_NAMES`: per follower :data:`LOG_ROWS` rows (follower-major: row
``2 f + j`` is component ``j`` of follower ``f``), ``u_leader`` two rows,
``X_log`` six rows per robot (``[x, y, theta, xdot, ydot, thetadot]`` of robot 0,
then robot 1, ...), then what the controllers saw (:data:`SEEN_ROWS` per follower) and,
per robot, the input the plant applied (``u_plant``, two rows) and whether a bound
clipped it (``at_limit``, one row). ``lost`` is not a row buffer: the losses are drawn
before the run (:mod:`runtime.scenario.imperfections`), and the runner adds their count.

True and seen. ``l``, ``psi``, ``q``, ``dq`` are the true values (the metrics use them);
``l_seen``, ``psi_seen``, ``x_seen``, ``leader_seen`` what each follower's controller saw
(``[sensing]``, ``[communication]``); in the paper's ideal conditions they are equal.
"""

from __future__ import annotations

import dataclasses
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from runtime.base.errors import FormationError

#: Per-period log rows of each follower in the backends' row buffers.
LOG_ROWS: dict[str, int] = {
    "l": 1,
    "psi": 1,
    "s": 2,
    "u": 2,
    "d": 2,
    "d_hat": 2,
    "theta_norm": 2,
}
#: Every row buffer, in the order of the team step's log outputs (the C backend's loop
#: writes the same order).
#: Per-period rows of each follower of what its controller saw.
SEEN_ROWS: dict[str, int] = {"l_seen": 1, "psi_seen": 1, "x_seen": 6, "leader_seen": 8}
#: Per-period rows of each robot: the input at the plant, whether a bound clipped it.
ROBOT_ROWS: dict[str, int] = {"u_plant": 2, "at_limit": 1}
LOG_NAMES: tuple[str, ...] = (*LOG_ROWS, "u_leader", "X_log", *SEEN_ROWS, *ROBOT_ROWS)

#: Shape of every array field: ``n`` samples, ``N`` robots, ``F`` followers.
_SHAPES: dict[str, tuple[str | int, ...]] = {
    "t": ("n",),
    "robot_ids": ("N",),
    "q": ("n", "N", 3),
    "dq": ("n", "N", 3),
    "follower_ids": ("F",),
    "leader_index": ("F",),
    "desired": ("F", 2),
    "l": ("n", "F"),
    "psi": ("n", "F"),
    "s": ("n", "F", 2),
    "u": ("n", "F", 2),
    "d": ("n", "F", 2),
    "d_hat": ("n", "F", 2),
    "theta_norm": ("n", "F", 2),
    "u_leader": ("n", 2),
    "delta": ("N", 2),
    "l_seen": ("n", "F"),
    "psi_seen": ("n", "F"),
    "x_seen": ("n", "F", 6),
    "leader_seen": ("n", "F", 8),
    "u_plant": ("n", "N", 2),
    "at_limit": ("n", "N"),
    "lost": ("n", "F"),
}
#: Fields a log may lack (older logs, hand-made ones): the ideal conditions' values.
OPTIONAL = ("l_seen", "psi_seen", "x_seen", "leader_seen", "u_plant", "at_limit", "lost")
_INTEGER_FIELDS = ("robot_ids", "follower_ids", "leader_index")
_TEXT_FIELDS = ("controller", "scenario")
#: NPZ entries derived from the fields (written for ``numpy.load`` users, recomputed on
#: reading).
DERIVED = ("v_perp",)


def row_counts(n_robots: int, n_followers: int) -> dict[str, int]:
    """Rows per logged period of every buffer, in the order of :data:`LOG_NAMES`."""
    rows = {n: k * n_followers for n, k in LOG_ROWS.items()}
    rows |= {"u_leader": 2, "X_log": 6 * n_robots}
    rows |= {n: k * n_followers for n, k in SEEN_ROWS.items()}
    return rows | {n: k * n_robots for n, k in ROBOT_ROWS.items()}


def row_buffers(n_samples: int, n_robots: int, n_followers: int) -> dict[str, np.ndarray]:
    """Zeroed row buffers ``{name: (rows, n_samples)}`` in the order of :data:`LOG_NAMES`.

    Each is the transposed view of a period-major float64 array, so the C backend
    writes one period's rows contiguously, straight into it.
    """
    return {n: np.zeros((n_samples, k)).T for n, k in row_counts(n_robots, n_followers).items()}


@dataclass(frozen=True, eq=False)
class SimulationLog:
    """One run of one controller: ``n`` samples, ``N`` robots (leader first), ``F = N - 1``
    followers. Sample ``m`` holds the values at the start of a logged controller period.

    ==================  ===========  ======================================================
    field               shape        meaning
    ==================  ===========  ======================================================
    ``t``               ``(n,)``     sample times [s], increasing
    ``robot_ids``       ``(N,)``     paper's robot numbers, leader first, then followers
    ``q``               ``(n,N,3)``  poses ``[x, y, theta]`` [m, m, rad] (eq. 1)
    ``dq``              ``(n,N,3)``  velocities ``[xdot, ydot, thetadot]`` [m/s, m/s, rad/s]
    ``follower_ids``    ``(F,)``     robot numbers of the followers; follower ``f`` is
                                     robot index ``f + 1``
    ``leader_index``    ``(F,)``     robot index of each follower's leader (0 = the leader)
    ``desired``         ``(F,2)``    ``x^d = [l^d, psi^d]`` per follower [m, rad]
    ``l``               ``(n,F)``    leader's centre to the follower's castor (eq. 4) [m]
    ``psi``             ``(n,F)``    relative angle (eq. 5) [rad], in ``(-pi, pi]``
    ``s``               ``(n,F,2)``  sliding surface (eq. 16) [m/s, rad/s]
    ``u``               ``(n,F,2)``  follower input ``[alpha, beta]`` (eq. 20) [m/s², rad/s²]
    ``d``               ``(n,F,2)``  true uncertainty ``d`` (eq. 8) [m/s², rad/s²]
    ``d_hat``           ``(n,F,2)``  FIS output (eq. 13) [m/s², rad/s²]; zeros for the
                                     sole SMC
    ``theta_norm``      ``(n,F,2)``  ``||Theta_q||``, Euclidean norm of column ``q`` of the
                                     follower's Theta (eq. 13) after the period's update
                                     (eq. 21); zeros for the sole SMC
    ``u_leader``        ``(n,2)``    the leader's input ``[alpha, beta]`` [m/s², rad/s²]
    ``controller``      ``str``      variant name (``ra-smc``, ``smc``, ``ra-smc-sat``)
    ``scenario``        ``str``      scenario name
    ``radius``          ``float``    robot radius r [m] (Remark 4: G is singular at l = r)
    ``delta``           ``(N,2)``    drawn parameter variations ``[eps, eps']`` per robot
                                     (eq. 3, 30) [1]
    ``l_seen``          ``(n,F)``    ``l`` as the follower's controller computed it from what
                                     it saw (``l`` is the true one) [m]
    ``psi_seen``        ``(n,F)``    ``psi`` likewise [rad]
    ``x_seen``          ``(n,F,6)``  the follower's own state as measured (``[sensing]``)
    ``leader_seen``     ``(n,F,8)``  the leader's message the follower held: its measured
                                     state and previous input ``[q, dq, U_prev]``
                                     (``[communication]``)
    ``u_plant``         ``(n,N,2)``  the input the plant applied to each robot, after its
                                     bounds (``[actuators]``) [m/s², rad/s²]
    ``at_limit``        ``(n,N)``    1 where a bound clipped the robot's input, else 0
    ``lost``            ``(n,F)``    messages of the follower's link lost so far (sent at
                                     this period or before)
    ==================  ===========  ======================================================

    The last seven fields are optional: left out (None), they take their values under
    the paper's ideal conditions (seen = true, ``u_plant`` the commanded inputs, no
    clipping, no losses; ``leader_seen``'s ``U_prev`` the leader's logged input of the
    previous sample).

    Floating fields are float64 arrays, the id fields integer arrays. A misshapen or
    mistyped field raises :class:`~runtime.base.errors.FormationError` naming it.

    Derived (a property, not a field, so it always agrees with ``q`` and ``dq``; the NPZ
    file carries it as an entry too, :data:`DERIVED`): ``v_perp`` ``(n, N)``, the lateral
    velocity ``-xdot sin theta + ydot cos theta`` [m/s] of every robot, which eq. (3)
    leaves undamped (``derive/lateral_slip.py``).
    """

    t: np.ndarray
    robot_ids: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    follower_ids: np.ndarray
    leader_index: np.ndarray
    desired: np.ndarray
    l: np.ndarray  # noqa: E741 -- the paper's symbol (eq. 4)
    psi: np.ndarray
    s: np.ndarray
    u: np.ndarray
    d: np.ndarray
    d_hat: np.ndarray
    theta_norm: np.ndarray
    u_leader: np.ndarray
    controller: str
    scenario: str
    radius: float
    delta: np.ndarray
    l_seen: np.ndarray | None = None
    psi_seen: np.ndarray | None = None
    x_seen: np.ndarray | None = None
    leader_seen: np.ndarray | None = None
    u_plant: np.ndarray | None = None
    at_limit: np.ndarray | None = None
    lost: np.ndarray | None = None

    def __post_init__(self) -> None:
        required = [n for n in _SHAPES if n not in OPTIONAL]
        for name in required:
            object.__setattr__(self, name, _array(name, getattr(self, name)))
        for name in _TEXT_FIELDS:
            if not isinstance(getattr(self, name), str):
                raise FormationError(
                    f"simulation log: {name} must be a string, got {type(getattr(self, name))}"
                )
        try:
            radius = float(self.radius)
        except (TypeError, ValueError):
            raise FormationError(
                f"simulation log: radius must be a number, got {self.radius!r}"
            ) from None
        object.__setattr__(self, "radius", radius)
        for name in ("t", "robot_ids", "follower_ids"):
            if getattr(self, name).ndim != 1:
                raise FormationError(
                    f"simulation log: {name} must have 1 dimension, "
                    f"got shape {getattr(self, name).shape}"
                )
        dims = {"n": self.t.shape[0], "N": self.robot_ids.shape[0], "F": self.follower_ids.shape[0]}
        if dims["N"] != dims["F"] + 1:
            raise FormationError(
                f"simulation log: {dims['N']} robots but {dims['F']} followers "
                "(expected one leader)"
            )
        self._check_shapes(required, dims)
        if np.any(self.leader_index < 0) or np.any(self.leader_index >= dims["N"]):
            raise FormationError(
                f"simulation log: leader_index {self.leader_index.tolist()} must be robot "
                f"indices 0 .. {dims['N'] - 1}"
            )
        ideal = self._ideal() if any(getattr(self, n) is None for n in OPTIONAL) else {}
        for name in OPTIONAL:
            if getattr(self, name) is None:
                object.__setattr__(self, name, ideal[name])
            object.__setattr__(self, name, _array(name, getattr(self, name)))
        self._check_shapes(OPTIONAL, dims)

    def _check_shapes(self, names: Sequence[str], dims: dict[str, int]) -> None:
        for name in names:
            symbolic = _SHAPES[name]
            expected = tuple(dims[k] if isinstance(k, str) else k for k in symbolic)
            shape = getattr(self, name).shape
            if shape != expected:
                text = ", ".join(str(k) for k in symbolic)
                raise FormationError(
                    f"simulation log: {name} has shape {shape}, expected ({text}) = {expected}"
                )

    def _ideal(self) -> dict[str, np.ndarray]:
        """The :data:`OPTIONAL` fields under the ideal conditions (class docstring)."""
        q, dq = np.asarray(self.q, dtype=float), np.asarray(self.dq, dtype=float)
        states = np.concatenate([q, dq], axis=2)
        lidx = np.asarray(self.leader_index, dtype=int)
        u = np.asarray(self.u, dtype=float)
        u_plant = np.concatenate([np.asarray(self.u_leader, dtype=float)[:, None, :], u], axis=1)
        prev = np.zeros_like(u_plant)
        prev[1:] = u_plant[:-1]
        n, f = np.shape(self.l)
        return {
            "l_seen": np.asarray(self.l, dtype=float),
            "psi_seen": np.asarray(self.psi, dtype=float),
            "x_seen": states[:, 1:],
            "leader_seen": np.concatenate([states[:, lidx], prev[:, lidx]], axis=2),
            "u_plant": u_plant,
            "at_limit": np.zeros(u_plant.shape[:2]),
            "lost": np.zeros((n, f)),
        }

    def __repr__(self) -> str:
        return (
            f"SimulationLog(scenario={self.scenario!r}, controller={self.controller!r}, "
            f"n_samples={self.n_samples}, n_robots={self.n_robots})"
        )

    @property
    def n_samples(self) -> int:
        """Number of logged samples ``n`` (periods run / ``log_every``, rounded up)."""
        return int(self.t.shape[0])

    @property
    def n_robots(self) -> int:
        """Number of robots ``N``, the leader included."""
        return int(self.robot_ids.shape[0])

    @property
    def n_followers(self) -> int:
        """Number of followers ``F = N - 1``."""
        return int(self.follower_ids.shape[0])

    @property
    def v_perp(self) -> np.ndarray:
        """``(n, N)`` lateral velocity ``-xdot sin theta + ydot cos theta`` [m/s] per robot."""
        th = self.q[..., 2]
        return -self.dq[..., 0] * np.sin(th) + self.dq[..., 1] * np.cos(th)

    @property
    def states(self) -> np.ndarray:
        """``(n, N, 6)`` robot states ``[x, y, theta, xdot, ydot, thetadot]`` (q, then dq)."""
        return np.concatenate([self.q, self.dq], axis=2)

    @classmethod
    def from_rows(
        cls,
        rows: Mapping[str, np.ndarray],
        *,
        period: float,
        robot_ids: tuple[int, ...],
        follower_ids: tuple[int, ...],
        leader_index: tuple[int, ...],
        desired: np.ndarray,
        controller: str,
        scenario: str,
        radius: float,
        delta: np.ndarray,
        lost: np.ndarray | None = None,
    ) -> SimulationLog:
        """The log of the backends' row buffers (module docstring), ``(rows, n)`` each,
        and the count of lost messages ``(n, F)`` (None: no losses).

        Sample ``m`` is taken at ``t = m * period`` (``period`` is the controller
        period times ``log_every``).
        """
        if set(rows) != set(LOG_NAMES):
            raise FormationError(
                f"simulation log: row buffers {sorted(rows)}, expected {sorted(LOG_NAMES)}"
            )
        n = rows["l"].shape[1]
        N, F = len(robot_ids), len(follower_ids)
        X = rows["X_log"].T.reshape(n, N, 6)
        # the fields are views of the row buffers, which the log then owns (the backends'
        # buffers are period-major, so the 2-D fields are contiguous)
        return cls(
            t=np.arange(n) * period,
            robot_ids=np.array(robot_ids),
            q=X[:, :, 0:3],
            dq=X[:, :, 3:6],
            follower_ids=np.array(follower_ids),
            leader_index=np.array(leader_index),
            desired=desired,
            l=rows["l"].T,
            psi=rows["psi"].T,
            s=rows["s"].T.reshape(n, F, 2),
            u=rows["u"].T.reshape(n, F, 2),
            d=rows["d"].T.reshape(n, F, 2),
            d_hat=rows["d_hat"].T.reshape(n, F, 2),
            theta_norm=rows["theta_norm"].T.reshape(n, F, 2),
            u_leader=rows["u_leader"].T,
            controller=controller,
            scenario=scenario,
            radius=radius,
            delta=delta,
            l_seen=rows["l_seen"].T,
            psi_seen=rows["psi_seen"].T,
            x_seen=rows["x_seen"].T.reshape(n, F, 6),
            leader_seen=rows["leader_seen"].T.reshape(n, F, 8),
            u_plant=rows["u_plant"].T.reshape(n, N, 2),
            at_limit=rows["at_limit"].T,
            lost=np.zeros((n, F)) if lost is None else lost,
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """The NPZ entries: every field as an array, in field order (scalars 0-d), then the
        :data:`DERIVED` arrays."""
        out = {f.name: np.asarray(getattr(self, f.name)) for f in dataclasses.fields(self)}
        return out | {name: getattr(self, name) for name in DERIVED}

    def to_npz(self, path: Path | str) -> Path:
        """Write the log to ``path`` as NPZ (``np.savez``: stored, not deflated).

        Doubles of a 20 s log deflate by about 10 % at a cost of about 0.2 s per run.
        Written under a temporary name and renamed, so a log file is never half-written.
        """
        path = Path(path)
        tmp = path.with_name(path.name + ".part")
        try:
            with open(tmp, "wb") as handle:
                arrays: dict[str, Any] = self.arrays()
                np.savez(handle, **arrays)
            tmp.replace(path)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise FormationError(f"cannot write {path}: {exc.strerror}") from None
        return path

    @classmethod
    def from_npz(cls, path: Path | str) -> SimulationLog:
        """Read a log written by :meth:`to_npz` (``allow_pickle=False``), validated; the
        :data:`DERIVED` entries are recomputed, not read."""
        path = Path(path)
        names = [f.name for f in dataclasses.fields(cls)]
        try:
            with np.load(path, allow_pickle=False) as z:
                files = set(z.files)
                missing = [n for n in names if n not in files and n not in OPTIONAL]
                if missing:
                    raise FormationError(f"{path}: not a simulation log: no {', '.join(missing)}")
                extra = sorted(files - set(names) - set(DERIVED))
                if extra:
                    raise FormationError(
                        f"{path}: not a simulation log: unknown {', '.join(extra)}"
                    )
                data = {n: z[n] for n in names if n in files}
        except FileNotFoundError:
            raise FormationError(f"{path}: no such file") from None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, AttributeError) as exc:
            raise FormationError(f"{path}: not a simulation log NPZ file ({exc})") from None
        for name in (*_TEXT_FIELDS, "radius"):
            if data[name].ndim != 0:
                raise FormationError(
                    f"{path}: {name} must be a scalar, got shape {data[name].shape}"
                )
            data[name] = data[name].item()
        try:
            return cls(**data)
        except FormationError as exc:
            raise FormationError(f"{path}: {exc}") from None


def _array(name: str, value: object) -> np.ndarray:
    """``value`` as the field's array: float64, or an integer array for the id fields."""
    arr = np.asarray(value)
    if name in _INTEGER_FIELDS:
        if arr.size == 0:
            return arr.astype(np.int64)
        if not np.issubdtype(arr.dtype, np.integer):
            raise FormationError(f"simulation log: {name} must be integers, got {arr.dtype}")
        return arr
    if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise FormationError(f"simulation log: {name} must be real numbers, got {arr.dtype}")
    return np.asarray(arr, dtype=np.float64)


__all__ = ["DERIVED", "LOG_NAMES", "LOG_ROWS", "OPTIONAL", "SimulationLog", "row_buffers"]

"""Scenarios as data: the simulations of the paper's §4 (and users' own) in TOML files.

A scenario fixes the robots (the leader's initial pose and reference velocities
``v_1^d``, ``w_1^d``; each follower's initial pose ``tau_k``, desired state
``x_1k^d = [l^d, psi^d]`` and leader), the uncertainties (eq. 30, 31), the
timing and, optionally, controller gains. :func:`load_scenario` validates a
file into the frozen dataclass :class:`Scenario` (through
:mod:`runtime.base.config`, as every configuration file); every problem is an
:class:`~runtime.base.errors.InputFileError` naming the file, the dotted key
(``followers[1].desired``, 0-based indices) and what is allowed. Nothing is
ever evaluated: values are TOML data.

File layout (``runtime/scenarios/line-circle.toml`` is a complete example)::

    name = "line-circle"          # default: the file's stem
    section = "4.1"               # of the paper (informational)
    title = "..."                 # informational
    model = "paper"               # a shipped model's name, or a path to a model file
                                  # (or a generated folder) relative to this file;
                                  # default "paper" (runtime/model_ref.py)
    radius = 0.05                 # robot radius r [m]; default 0.05
    duration = 20.0               # [s]; default 20
    dt = 1e-3                     # plant step [s]; default 1e-3
    controller_period = 1e-3      # T [s], a multiple of dt; default 1e-3
    speed_limit = 20.0            # optional [m/s]: a robot faster than this stops the run

    [leader]                      # required
    id = 1                        # paper's robot number; default 1
    pose = [0.5, 0.0, {pi = 0.5}] # [x, y, theta], required
    v = 0.5                       # v_1^d [m/s]: a number or a sinusoid table
    w = {amplitude = 1.0, omega = 1.0}   # w_1^d [rad/s]: offset + A sin(omega t + phase)
    disturbance = {...}           # optional per-robot override of pi (eq. 31)
    delta = [0.1, -0.05]          # optional fixed [eps, eps'] instead of a draw

    [[followers]]                 # one table per follower, at least one
    id = 2                        # required, unique
    pose = [0.8, -0.4, 0.0]       # required
    desired = [0.13, {pi = 0.5}]  # required [l^d, psi^d], l^d > radius
    leader = 1                    # default 1; another follower gives a chain
    paper_x0 = [0.5, {pi = 0.8}]  # optional: x^0 as printed in the paper
    disturbance = {...}           # optional, as for the leader
    delta = [...]                 # optional, as for the leader

    [disturbance.leader]          # eq. 31 defaults; the tables are optional
    amplitude = 0.5               # a number (all of x, y, theta) or [ax, ay, atheta]
    omega = {pi = 2.0}            # angular frequency [rad/s]
    phase = 0.0                   # default 0
    [disturbance.follower]
    amplitude = 0.2
    omega = {pi = 1.0}

    [delta]                       # eq. 30; optional
    low = -0.15
    high = 0.15
    seed = 0

    [controller]                  # optional: ControllerConfig.from_mapping keys
    [controller.adaptation]       # optional: law = "paper" | "sigma" | "projection",
                                  # sigma >= 0 (sigma * controller_period < 1), bound >= 0
    [fuzzy]                       # optional: FuzzyConfig.from_mapping keys
    [leader_controller]           # optional: LeaderConfig.from_mapping keys

Numbers: wherever a real number is expected, ``{pi = k}`` means ``k * pi``
(so ``{pi = 0.75}`` is 3 pi / 4); integers are accepted as reals. A per-robot
``disturbance`` table may give only some keys; the others come from the
robot's role (``disturbance.leader`` / ``disturbance.follower``).
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from runtime.base import paths
from runtime.base.config import REQUIRED, Table, describe, parse_toml, read_toml
from runtime.base.errors import FormationError, InputFileError
from runtime.disturbances import (
    PAPER_FOLLOWER_PI,
    PAPER_LEADER_PI,
    DeltaSpec,
    ExternalDisturbance,
    draw_delta,
)
from runtime.fuzzy import FuzzyConfig
from runtime.leader import LeaderConfig, Reference, Signal
from runtime.sliding_mode import ControllerConfig

#: Folder of the scenario files shipped with the runtime.
SCENARIO_DIR = paths.SCENARIOS_DIR
#: The largest robot number: a C ``int`` and an int64 in the NPZ logs.
MAX_ROBOT_ID = 2**31 - 1


@dataclass(frozen=True)
class LeaderSpec:
    """The leader: robot number, initial pose, reference unicycle, uncertainties."""

    id: int
    pose: tuple[float, float, float]
    reference: Reference
    disturbance: ExternalDisturbance
    delta: tuple[float, float] | None = None


@dataclass(frozen=True)
class FollowerSpec:
    """A follower: robot number, initial pose, desired ``[l^d, psi^d]``, its leader."""

    id: int
    pose: tuple[float, float, float]
    desired: tuple[float, float]
    leader: int
    disturbance: ExternalDisturbance
    delta: tuple[float, float] | None = None
    paper_x0: tuple[float, float] | None = None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the file layout)."""

    name: str
    leader: LeaderSpec
    followers: tuple[FollowerSpec, ...]
    section: str = ""
    title: str = ""
    model: str = "paper"
    radius: float = 0.05
    duration: float = 20.0
    dt: float = 1e-3
    controller_period: float = 1e-3
    #: A run stops at the first period where a robot's speed ``sqrt(xdot^2 + ydot^2)``
    #: exceeds it [m/s] (:mod:`runtime.outcome`); None: no limit.
    speed_limit: float | None = None
    delta: DeltaSpec = field(default_factory=DeltaSpec)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    fuzzy: FuzzyConfig = field(default_factory=FuzzyConfig)
    leader_controller: LeaderConfig = field(default_factory=LeaderConfig)
    source: str = ""

    @property
    def robot_ids(self) -> tuple[int, ...]:
        """Robot numbers, leader first, then the followers in file order."""
        return (self.leader.id, *(f.id for f in self.followers))

    @property
    def follower_ids(self) -> tuple[int, ...]:
        """Follower robot numbers in file order."""
        return tuple(f.id for f in self.followers)

    @property
    def controller_every(self) -> int:
        """Plant steps per controller period ``T / dt`` (an integer)."""
        return round(self.controller_period / self.dt)

    @property
    def n_steps(self) -> int:
        """Plant steps of the whole run, ``duration / dt`` rounded."""
        return round(self.duration / self.dt)

    def initial_poses(self) -> np.ndarray:
        """Initial poses ``(N, 3)`` in :attr:`robot_ids` order."""
        return np.array([self.leader.pose, *(f.pose for f in self.followers)], dtype=float)

    def desired(self) -> np.ndarray:
        """Desired states ``(F, 2)`` in follower order."""
        return np.array([f.desired for f in self.followers], dtype=float)

    def leader_indices(self) -> np.ndarray:
        """For each follower, the index of its leader in :attr:`robot_ids`, ``(F,)``."""
        pos = {n: j for j, n in enumerate(self.robot_ids)}
        return np.array([pos[f.leader] for f in self.followers], dtype=int)

    def disturbances(self) -> tuple[ExternalDisturbance, ...]:
        """``pi`` specs (eq. 31) in :attr:`robot_ids` order."""
        return (self.leader.disturbance, *(f.disturbance for f in self.followers))

    def draw_delta(self) -> np.ndarray:
        """``[eps, eps']`` (eq. 30) per robot, ``(N, 2)``, fixed values honoured."""
        fixed = {self.leader.id: self.leader.delta} if self.leader.delta else {}
        fixed |= {f.id: f.delta for f in self.followers if f.delta}
        return draw_delta(self.delta, self.robot_ids, fixed)


# --------------------------------------------------------------------------- loading


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in ``runtime/scenarios/``."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """Resolve a bare name (``line-circle``) in ``runtime/scenarios/``, else a file path.

    A bare name has no path separator and no ``.toml`` suffix.
    """
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in text or "\\" in text or text.endswith(".toml"):
        return Path(name_or_path)
    path = SCENARIO_DIR / f"{text}.toml"
    if not path.is_file():
        raise InputFileError(
            text, "<name>", f"no scenario of that name; available: {', '.join(scenario_names())}"
        )
    return path


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario by bare name or by path (module docstring)."""
    path = scenario_path(name_or_path)
    _, data = read_toml(path)
    return _scenario(data, str(path))


def parse_scenario(text: str, source: str | Path = "<string>") -> Scenario:
    """Parse TOML text into a :class:`Scenario`; ``source`` names it in errors."""
    return _scenario(parse_toml(text, source), str(source))


# --------------------------------------------------------------------------- validation

_TOP_KEYS = (
    "name", "section", "title", "model", "radius", "duration", "dt",
    "controller_period", "speed_limit", "leader", "followers", "disturbance", "delta",
    "controller", "fuzzy", "leader_controller",
)  # fmt: skip
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
_MODEL_RE = re.compile(r"[^\x00-\x1f\x7f]+")  # a name or a path: printable, one line


def _model_reference(top: Table, source: str) -> str:
    """The ``model`` key: a shipped model's name as written, or a path (to a model file or
    a generated folder) made absolute from the scenario file's folder; what it names is
    :func:`runtime.model_ref.resolve_model`'s to check."""
    model = top.string(
        "model", "paper", pattern=_MODEL_RE,
        what="a shipped model's name or a path to a model file (relative to this file)",
    )  # fmt: skip
    if not any(c in model for c in "/\\.") or source.startswith("<"):
        return model
    path = Path(model).expanduser()
    return str((Path(source).parent / path).resolve())


def _scenario(data: dict, source: str) -> Scenario:
    top = Table(data, source, allowed=_TOP_KEYS, required=("leader", "followers"),
                pi_multiples=True)  # fmt: skip
    if "name" not in data and not _NAME_RE.fullmatch(Path(source).stem):
        where = source if source.isprintable() else repr(source)
        raise FormationError(
            f"{where}: no 'name' key, and the file name {Path(source).stem!r} "
            "is no scenario name (letters, digits, '-', '_' or '.'): add a 'name' key"
        )
    name = top.string(
        "name", Path(source).stem, pattern=_NAME_RE, what="letters, digits, '-', '_' or '.'"
    )
    model = _model_reference(top, source)
    radius = top.number("radius", 0.05, above=0.0)
    duration = top.number("duration", 20.0, above=0.0)
    dt = top.number("dt", 1e-3, above=0.0)
    period = top.number("controller_period", 1e-3, above=0.0)
    for key, x in (("radius", radius), ("controller_period", period)):
        if x < sys.float_info.min:  # fsmc_init's isnormal
            raise top.error(key, f"must be a normal number, got the subnormal {x!r}")
    ratio = period / dt
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise top.error(
            "controller_period", f"must be a whole multiple of dt = {dt!r}, got {period!r}"
        )
    if duration < period:
        raise top.error("duration", "must be at least one controller period")
    speed_limit = top.number("speed_limit", above=0.0) if "speed_limit" in top else None

    dist = top.table("disturbance", allowed=("leader", "follower"))
    pi_leader = _pi(dist.table("leader", allowed=_PI_KEYS), PAPER_LEADER_PI)
    pi_follower = _pi(dist.table("follower", allowed=_PI_KEYS), PAPER_FOLLOWER_PI)
    leader = _leader(top, pi_leader)
    followers = _followers(top, pi_follower, leader.id, radius)
    for key, rid in (
        ("leader.id", leader.id),
        *((f"followers[{j}].id", f.id) for j, f in enumerate(followers)),
    ):
        if rid > MAX_ROBOT_ID:
            raise top.error(key, f"robot numbers go up to {MAX_ROBOT_ID}, got {rid}")

    d = top.table("delta", allowed=("low", "high", "seed"))
    low = d.number("low", -0.15, above=-1.0)
    high = d.number("high", 0.15)
    if high < low:
        raise d.error("high", f"must be >= delta.low = {low!r}")
    delta = DeltaSpec(low, high, d.integer("seed", 0, minimum=0))
    controller = ControllerConfig.from_mapping(
        top.raw("controller", {}), source=source, prefix="controller"
    )
    if not controller.sigma * period < 1.0:
        # the leak factor 1 - T sigma of the sigma-modification must stay in (0, 1]
        raise top.error(
            "controller.adaptation.sigma",
            f"sigma * controller_period must be < 1, got {controller.sigma!r} * {period!r}",
        )
    return Scenario(
        name=name,
        leader=leader,
        followers=followers,
        section=top.string("section", ""),
        title=top.string("title", ""),
        model=model,
        radius=radius,
        duration=duration,
        dt=dt,
        controller_period=period,
        speed_limit=speed_limit,
        delta=delta,
        controller=controller,
        fuzzy=FuzzyConfig.from_mapping(top.raw("fuzzy", {}), source=source, prefix="fuzzy"),
        leader_controller=LeaderConfig.from_mapping(
            top.raw("leader_controller", {}), source=source, prefix="leader_controller"
        ),
        source=source,
    )


_PI_KEYS = ("amplitude", "omega", "phase")
_SIGNAL_KEYS = ("offset", "amplitude", "omega", "phase")


def _pi(t: Table, base: ExternalDisturbance) -> ExternalDisturbance:
    """Eq. 31 ``pi`` of a ``disturbance`` table; absent keys come from ``base``."""
    return ExternalDisturbance(
        _triple(
            t.vector("amplitude", 3, base.amplitude, what="[a_x, a_y, a_theta]", broadcast=True)
        ),
        t.number("omega", base.omega),
        t.number("phase", base.phase),
    )


def _signal(t: Table, name: str) -> Signal:
    """A velocity reference: a constant, or ``{offset, amplitude, omega, phase}``."""
    v = t.raw(name)
    if isinstance(v, dict) and set(v) != {"pi"}:
        s = t.table(name, allowed=_SIGNAL_KEYS, required=("amplitude", "omega"))
        return Signal(
            offset=s.number("offset", 0.0),
            amplitude=s.number("amplitude"),
            omega=s.number("omega"),
            phase=s.number("phase", 0.0),
        )
    if not isinstance(v, int | float | dict) or isinstance(v, bool):
        raise t.error(
            name,
            "expected a number or {pi = k} (k times pi) (a constant) or a table "
            f"{{offset, amplitude, omega, phase}}, got {describe(v)}",
        )
    return Signal.constant(t.number(name))


def _delta_pair(t: Table) -> tuple[float, float] | None:
    """A fixed ``[eps, eps']`` (eq. 30) instead of a draw, or None."""
    if "delta" not in t:
        return None
    pair = t.vector("delta", 2, what="[eps, eps'] (eq. 30)")
    if min(pair) <= -1.0:
        raise t.error("delta", "entries must be > -1 (I + Delta must stay positive)")
    return _pair(pair)


def _pair(v: tuple[float, ...]) -> tuple[float, float]:
    """A checked two-vector as a pair (for the type checker)."""
    return v[0], v[1]


def _triple(v: tuple[float, ...]) -> tuple[float, float, float]:
    """A checked three-vector as a triple (for the type checker)."""
    return v[0], v[1], v[2]


def _pose(t: Table) -> tuple[float, float, float]:
    return _triple(t.vector("pose", 3, what="a pose [x, y, theta]"))


def _leader(top: Table, pi: ExternalDisturbance) -> LeaderSpec:
    allowed = ("id", "pose", "v", "w", "disturbance", "delta")
    t = top.table("leader", allowed=allowed, required=("pose", "v", "w"), default=REQUIRED)
    pose = _pose(t)
    return LeaderSpec(
        id=t.integer("id", 1, minimum=1),
        pose=pose,
        reference=Reference(pose, _signal(t, "v"), _signal(t, "w")),
        disturbance=_pi(t.table("disturbance", allowed=_PI_KEYS), pi),
        delta=_delta_pair(t),
    )


def _followers(
    top: Table, pi: ExternalDisturbance, leader_id: int, radius: float
) -> tuple[FollowerSpec, ...]:
    allowed = ("id", "pose", "desired", "leader", "disturbance", "delta", "paper_x0")
    out: list[FollowerSpec] = []
    seen = {leader_id: "leader.id"}
    for t in top.tables("followers", allowed=allowed, required=("id", "pose", "desired")):
        fid = t.integer("id", minimum=1)
        if fid in seen:
            raise t.error("id", f"robot number {fid} is already used by {seen[fid]}")
        seen[fid] = t.key("id")
        desired = _pair(t.vector("desired", 2, what="[l^d, psi^d]"))
        if desired[0] <= radius:
            raise t.error(
                "desired[0]",
                f"l^d must exceed the robot radius {radius!r} (Remark 4: det G = r / l)",
            )
        out.append(
            FollowerSpec(
                id=fid,
                pose=_pose(t),
                desired=desired,
                leader=t.integer("leader", leader_id, minimum=1),
                disturbance=_pi(t.table("disturbance", allowed=_PI_KEYS), pi),
                delta=_delta_pair(t),
                paper_x0=_pair(t.vector("paper_x0", 2, what="[l^0, psi^0]"))
                if "paper_x0" in t
                else None,
            )
        )
    # every leader exists, and following the chain always ends at the leader
    ids = {f.id: f for f in out}
    for j, f in enumerate(out):
        key = f"followers[{j}].leader"
        if f.leader == f.id:
            raise InputFileError(top.source, key, "a follower cannot follow itself")
        if f.leader != leader_id and f.leader not in ids:
            known = ", ".join(str(n) for n in (leader_id, *ids))
            raise InputFileError(top.source, key, f"no robot number {f.leader}; robots: {known}")
        chain, cur = {f.id}, f
        while cur.leader != leader_id:
            if cur.leader in chain:
                raise InputFileError(
                    top.source, key, "leader chain has a cycle (never reaches the leader)"
                )
            chain.add(cur.leader)
            cur = ids[cur.leader]
    return tuple(out)

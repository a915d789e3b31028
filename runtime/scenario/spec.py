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
                                  # default "paper" (runtime/model/reference.py)
    model_ll = "l-l"              # the l-l model of followers with two leaders (a name or a
                                  # path, as model); default "l-l"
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
                                  # leader = [i, j]: the l-l scheme, desired = [l_ik, l_jk]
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
    [fuzzy.l-l]                   # optional: the l-l FIS's memberships (control/ll_scheme.py)
    [leader_controller]           # optional: LeaderConfig.from_mapping keys

    [sensing]                     # optional (runtime/scenario/imperfections.py): every robot's
    noise = { position = 0.002, angle = 0.005, rate = 0.01 }  # measurement noise std
    [communication]               # optional: the link into every follower
    delay = 0.02                  # [s], a whole number of controller periods
    loss = 0.1                    # probability that a period's message is lost
    [actuators]                   # optional: every robot's input bounds at the plant
    limit = [2.0, 20.0]           # [alpha_max, beta_max]
    plant = "model"               # or "mujoco"; with options: [plant] use = "mujoco" and
                                  # [plant.mujoco] (runtime/scenario/plant_options.py)

Numbers: wherever a real number is expected, ``{pi = k}`` means ``k * pi``
(so ``{pi = 0.75}`` is 3 pi / 4); integers are accepted as reals. A per-robot
``disturbance`` table may give only some keys; the others come from the
robot's role (``disturbance.leader`` / ``disturbance.follower``). Likewise a
follower's ``sensing``, ``communication`` and ``actuators`` tables (the leader's
``sensing`` and ``actuators``) override keys of the top-level tables, e.g.
``communication = { delay = 0.05 }`` in one ``[[followers]]`` table. The defaults are
the paper's ideal conditions: no noise, no delay, no loss, no bounds.

Two schemes in one team (Desai's formations). A follower with one leader keeps
``[l, psi]`` to it with the scenario's ``model`` (an l-psi model); a follower with
``leader = [i, j]`` keeps ``desired = [l_ik, l_jk]`` to the centres of robots ``i`` and
``j`` with the l-l model ``model_ll`` (:mod:`runtime.control.ll_scheme`). Both models must have
the same order.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from runtime.base import paths
from runtime.base.config import REQUIRED, Table, describe, parse_toml, read_toml
from runtime.base.errors import FormationError, InputFileError
from runtime.base.paths import shipped_or_path
from runtime.control.fuzzy import FuzzyConfig
from runtime.control.leader import LeaderConfig, Reference, Signal
from runtime.control.ll_scheme import (
    FUZZY_KEY,
    LL_INPUT_NAMES,
    ll_fuzzy_defaults,
    ll_fuzzy_from_mapping,
)
from runtime.control.sliding_mode import ControllerConfig
from runtime.scenario.disturbances import (
    PAPER_FOLLOWER_PI,
    PAPER_LEADER_PI,
    DeltaSpec,
    ExternalDisturbance,
    draw_delta,
)
from runtime.scenario.imperfections import ActuatorSpec, CommunicationSpec, SensingSpec, Streams
from runtime.scenario.plant_options import parse_plant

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
    sensing: SensingSpec = SensingSpec()
    actuators: ActuatorSpec = ActuatorSpec()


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
    sensing: SensingSpec = SensingSpec()
    communication: CommunicationSpec = CommunicationSpec()
    actuators: ActuatorSpec = ActuatorSpec()
    #: The second reference robot of the l-l scheme (``leader = [i, j]``), else None.
    leader_j: int | None = None

    @property
    def scheme(self) -> str:
        """``"l-l"`` with two reference robots, else ``"l-psi"``."""
        return "l-psi" if self.leader_j is None else "l-l"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the file layout)."""

    name: str
    leader: LeaderSpec
    followers: tuple[FollowerSpec, ...]
    section: str = ""
    title: str = ""
    model: str = "paper"
    #: The l-l model of the followers with two reference robots.
    model_ll: str = "l-l"
    radius: float = 0.05
    duration: float = 20.0
    dt: float = 1e-3
    controller_period: float = 1e-3
    #: A run stops at the first period where a robot's speed ``sqrt(xdot^2 + ydot^2)``
    #: exceeds it [m/s] (:mod:`runtime.team.stops`); None: no limit.
    speed_limit: float | None = None
    delta: DeltaSpec = field(default_factory=DeltaSpec)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    fuzzy: FuzzyConfig = field(default_factory=FuzzyConfig)
    leader_controller: LeaderConfig = field(default_factory=LeaderConfig)
    source: str = ""
    #: The memberships of the l-l followers' FIS (``[fuzzy.l-l]``).
    fuzzy_ll: FuzzyConfig = field(default_factory=ll_fuzzy_defaults)
    #: The plant the robots run on: "model" (eq. 3) or "mujoco" (:mod:`runtime.sim.plants`).
    plant: str = "model"
    #: ``[plant.mujoco]``, checked, as sorted ``(key, value)`` pairs.
    plant_options: tuple = ()

    @property
    def has_ll(self) -> bool:
        """Whether a follower keeps two distances (the l-l scheme)."""
        return any(f.leader_j is not None for f in self.followers)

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

    def second_leader_indices(self) -> np.ndarray:
        """For each follower, the index of its second reference robot (l-l), else -1."""
        pos = {n: j for j, n in enumerate(self.robot_ids)}
        return np.array(
            [-1 if f.leader_j is None else pos[f.leader_j] for f in self.followers], dtype=int
        )

    def disturbances(self) -> tuple[ExternalDisturbance, ...]:
        """``pi`` specs (eq. 31) in :attr:`robot_ids` order."""
        return (self.leader.disturbance, *(f.disturbance for f in self.followers))

    def sensing(self) -> tuple[SensingSpec, ...]:
        """Measurement noise of every robot, in :attr:`robot_ids` order."""
        return (self.leader.sensing, *(f.sensing for f in self.followers))

    def communication(self) -> tuple[CommunicationSpec, ...]:
        """The link into every follower, in follower order."""
        return tuple(f.communication for f in self.followers)

    def actuators(self) -> tuple[ActuatorSpec, ...]:
        """Input bounds of every robot, in :attr:`robot_ids` order."""
        return (self.leader.actuators, *(f.actuators for f in self.followers))

    def delays(self) -> tuple[int, ...]:
        """The link delay into every follower in controller periods."""
        return tuple(c.periods(self.controller_period) for c in self.communication())

    def streams(self) -> Streams:
        """The run's random streams (:mod:`runtime.scenario.imperfections`), from the scenario's
        seed (``[delta] seed``, ``--seed``)."""
        return Streams(
            self.delta.seed,
            self.robot_ids,
            self.sensing(),
            self.follower_ids,
            self.communication(),
            self.delays(),
        )

    @property
    def ideal(self) -> bool:
        """The paper's conditions: no noise, an ideal link, no input bounds."""
        return (
            all(s.ideal for s in self.sensing())
            and all(c.ideal for c in self.communication())
            and all(a.ideal for a in self.actuators())
        )

    def with_imperfections(
        self,
        sensing: SensingSpec | None = None,
        communication: CommunicationSpec | None = None,
        actuators: ActuatorSpec | None = None,
    ) -> Scenario:
        """The scenario with the given settings for every robot (sensing, actuators) and
        every follower's link (communication); ``None`` keeps what each has."""

        leader = dataclasses.replace(
            self.leader,
            sensing=sensing or self.leader.sensing,
            actuators=actuators or self.leader.actuators,
        )
        followers = tuple(
            dataclasses.replace(
                f,
                sensing=sensing or f.sensing,
                communication=communication or f.communication,
                actuators=actuators or f.actuators,
            )
            for f in self.followers
        )
        if communication is not None:
            _check_delay(communication, self.controller_period)
        return dataclasses.replace(self, leader=leader, followers=followers)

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
    return shipped_or_path(name_or_path, SCENARIO_DIR, "scenario")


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
    "name", "section", "title", "model", "model_ll", "radius", "duration", "dt",
    "controller_period", "speed_limit", "leader", "followers", "disturbance", "delta",
    "controller", "fuzzy", "leader_controller", "sensing", "communication", "actuators",
    "plant",
)  # fmt: skip
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
_MODEL_RE = re.compile(r"[^\x00-\x1f\x7f]+")  # a name or a path: printable, one line


def _model_reference(top: Table, source: str, key: str = "model", default: str = "paper") -> str:
    """A model key (``model``, ``model_ll``): a shipped model's name as written, or a path
    (to a model file or a generated folder) made absolute from the scenario file's folder;
    what it names is :func:`runtime.model.reference.resolve_model`'s to check."""
    model = top.string(
        key, default, pattern=_MODEL_RE,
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
    model_ll = _model_reference(top, source, "model_ll", "l-l")
    radius = top.number("radius", 0.05, above=0.0)
    duration = top.number("duration", 20.0, above=0.0)
    dt = top.number("dt", 1e-3, above=0.0)
    period = top.number("controller_period", 1e-3, above=0.0)
    for key, x in (("radius", radius), ("controller_period", period)):
        if x < sys.float_info.min:  # fsmc_init's isnormal
            raise top.error(key, f"must be a normal number, got the subnormal {x!r}")
    ratio = period / dt
    if not ratio <= 1e6:  # also infinite: dt = 5e-324
        raise top.error("dt", f"gives {ratio:.3g} plant steps per controller period; at most 1e6")
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise top.error(
            "controller_period", f"must be a whole multiple of dt = {dt!r}, got {period!r}"
        )
    if duration < period:
        raise top.error("duration", "must be at least one controller period")
    speed_limit = top.number("speed_limit", above=0.0) if "speed_limit" in top else None
    plant, plant_options = parse_plant(top, radius, period)

    dist = top.table("disturbance", allowed=("leader", "follower"))
    pi_leader = _pi(dist.table("leader", allowed=_PI_KEYS), PAPER_LEADER_PI)
    pi_follower = _pi(dist.table("follower", allowed=_PI_KEYS), PAPER_FOLLOWER_PI)
    defaults = _Defaults(
        _sensing(top.table("sensing", allowed=_SENSING_KEYS), SensingSpec()),
        _communication(top.table("communication", allowed=_LINK_KEYS), CommunicationSpec(), period),
        _actuators(top.table("actuators", allowed=_ACTUATOR_KEYS), ActuatorSpec()),
    )
    leader = _leader(top, pi_leader, defaults)
    followers = _followers(top, pi_follower, leader.id, radius, defaults, period)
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
    raw_fuzzy = top.raw("fuzzy", {})
    raw_ll: object = {}
    if isinstance(raw_fuzzy, dict) and FUZZY_KEY in raw_fuzzy:
        raw_fuzzy = dict(raw_fuzzy)
        raw_ll = raw_fuzzy.pop(FUZZY_KEY)
    fuzzy_cfg = FuzzyConfig.from_mapping(raw_fuzzy, source=source, prefix="fuzzy")
    fuzzy_ll = ll_fuzzy_from_mapping(
        raw_ll, source=source, prefix=f"fuzzy.{FUZZY_KEY}", levels=fuzzy_cfg.n_levels
    )
    fuzzy_ll = dataclasses.replace(fuzzy_ll, truncate=fuzzy_cfg.truncate)  # [fuzzy] truncate
    if fuzzy_cfg.n_inputs != len(LL_INPUT_NAMES) and any(f.leader_j for f in followers):
        raise top.error("fuzzy", "an l-l follower needs four FIS inputs, as [fuzzy.l-l]")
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
        fuzzy=fuzzy_cfg,
        fuzzy_ll=fuzzy_ll,
        model_ll=model_ll,
        plant=plant,
        plant_options=plant_options,
        leader_controller=LeaderConfig.from_mapping(
            top.raw("leader_controller", {}), source=source, prefix="leader_controller"
        ),
        source=source,
    )


_PI_KEYS = ("amplitude", "omega", "phase")
_SENSING_KEYS = ("noise",)
_NOISE_KEYS = ("position", "angle", "rate")
_LINK_KEYS = ("delay", "loss")
_ACTUATOR_KEYS = ("limit",)


@dataclass(frozen=True)
class _Defaults:
    """The top-level ``[sensing]``, ``[communication]``, ``[actuators]`` of a file: what
    every robot has unless its own table overrides keys of it."""

    sensing: SensingSpec
    communication: CommunicationSpec
    actuators: ActuatorSpec


def _sensing(t: Table, base: SensingSpec) -> SensingSpec:
    """A ``sensing`` table: ``noise = {position, angle, rate}`` standard deviations."""
    noise = t.table("noise", allowed=_NOISE_KEYS)
    return SensingSpec(
        noise.number("position", base.position, at_least=0.0),
        noise.number("angle", base.angle, at_least=0.0),
        noise.number("rate", base.rate, at_least=0.0),
    )


def _check_delay(spec: CommunicationSpec, period: float) -> int:
    try:
        return spec.periods(period)
    except ValueError as exc:
        raise FormationError(str(exc)) from None


def _communication(t: Table, base: CommunicationSpec, period: float) -> CommunicationSpec:
    """A ``communication`` table: ``delay`` [s], a whole number of controller periods, and
    ``loss``, the probability that a period's message is lost."""
    delay = t.number("delay", base.delay, at_least=0.0)
    k = delay / period
    if not k < 2**31:
        raise t.error("delay", f"must be at most {2**31 - 1} controller periods, got {delay!r} s")
    if abs(k - round(k)) > 1e-9 * max(1.0, k):
        raise t.error(
            "delay",
            f"must be a whole number of controller periods (controller_period = {period!r} s), "
            f"got {delay!r} s = {k:.6g} periods",
        )
    loss = t.number("loss", base.loss, at_least=0.0)
    if not loss < 1.0:
        raise t.error("loss", f"must be a probability below 1, got {loss!r}")
    return CommunicationSpec(delay, loss)


def _actuators(t: Table, base: ActuatorSpec) -> ActuatorSpec:
    """An ``actuators`` table: ``limit = [alpha_max, beta_max]`` at the plant."""
    limit = t.vector("limit", 2, base.limit, what="[alpha_max, beta_max]", above=0.0)
    return ActuatorSpec(_pair(limit))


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


def _leader(top: Table, pi: ExternalDisturbance, defaults: _Defaults) -> LeaderSpec:
    allowed = ("id", "pose", "v", "w", "disturbance", "delta", "sensing", "actuators")
    t = top.table("leader", allowed=allowed, required=("pose", "v", "w"), default=REQUIRED)
    pose = _pose(t)
    return LeaderSpec(
        id=t.integer("id", 1, minimum=1),
        pose=pose,
        reference=Reference(pose, _signal(t, "v"), _signal(t, "w")),
        disturbance=_pi(t.table("disturbance", allowed=_PI_KEYS), pi),
        delta=_delta_pair(t),
        sensing=_sensing(t.table("sensing", allowed=_SENSING_KEYS), defaults.sensing),
        actuators=_actuators(t.table("actuators", allowed=_ACTUATOR_KEYS), defaults.actuators),
    )


def _followers(
    top: Table,
    pi: ExternalDisturbance,
    leader_id: int,
    radius: float,
    defaults: _Defaults,
    period: float,
) -> tuple[FollowerSpec, ...]:
    allowed: tuple[str, ...] = ("id", "pose", "desired", "leader", "disturbance", "delta")
    allowed += ("paper_x0", "sensing", "communication", "actuators")
    out: list[FollowerSpec] = []
    seen = {leader_id: "leader.id"}
    for t in top.tables("followers", allowed=allowed, required=("id", "pose", "desired")):
        fid = t.integer("id", minimum=1)
        if fid in seen:
            raise t.error("id", f"robot number {fid} is already used by {seen[fid]}")
        seen[fid] = t.key("id")
        leader, leader_j = _references(t, leader_id)
        if leader_j is None:
            desired = _pair(t.vector("desired", 2, what="[l^d, psi^d]"))
            if desired[0] <= radius:
                raise t.error(
                    "desired[0]",
                    f"l^d must exceed the robot radius {radius!r} (Remark 4: det G = r / l)",
                )
        else:
            desired = _pair(t.vector("desired", 2, what="[l_ik^d, l_jk^d] (leader = [i, j])"))
            for n in (0, 1):
                if desired[n] <= radius:
                    raise t.error(
                        f"desired[{n}]", f"a distance must exceed the robot radius {radius!r}"
                    )
        out.append(
            FollowerSpec(
                id=fid,
                pose=_pose(t),
                desired=desired,
                leader=leader,
                leader_j=leader_j,
                disturbance=_pi(t.table("disturbance", allowed=_PI_KEYS), pi),
                delta=_delta_pair(t),
                paper_x0=_pair(t.vector("paper_x0", 2, what="[l^0, psi^0]"))
                if "paper_x0" in t
                else None,
                sensing=_sensing(t.table("sensing", allowed=_SENSING_KEYS), defaults.sensing),
                communication=_communication(
                    t.table("communication", allowed=_LINK_KEYS), defaults.communication, period
                ),
                actuators=_actuators(
                    t.table("actuators", allowed=_ACTUATOR_KEYS), defaults.actuators
                ),
            )
        )
    # every reference robot exists, and following the references always ends at the leader
    ids = {f.id: f for f in out}
    safe: set[int] = set()
    for j, f in enumerate(out):
        key = f"followers[{j}].leader"
        for ref in _refs(f):
            if ref == f.id:
                raise InputFileError(top.source, key, "a follower cannot follow itself")
            if ref != leader_id and ref not in ids:
                known = ", ".join(str(n) for n in (leader_id, *ids))
                raise InputFileError(top.source, key, f"no robot number {ref}; robots: {known}")
        _no_cycle(f, ids, leader_id, InputFileError(
            top.source, key, "leader chain has a cycle (never reaches the leader)"
        ), safe)  # fmt: skip
    return tuple(out)


def _refs(f: FollowerSpec) -> tuple[int, ...]:
    return (f.leader,) if f.leader_j is None else (f.leader, f.leader_j)


def _no_cycle(
    f: FollowerSpec,
    ids: dict[int, FollowerSpec],
    leader_id: int,
    error: InputFileError,
    safe: set[int],
) -> None:
    """Raise ``error`` when a chain of reference robots from ``f`` returns to a robot.
    ``safe`` holds the robots already shown to lead to the leader alone; shared by the
    calls for every follower, it makes the whole check linear in the references (a depth
    first search that visits each robot once)."""
    if f.id in safe:
        return
    on_path = {f.id}
    stack = [(f, iter(_refs(f)))]
    while stack:
        cur, refs = stack[-1]
        ref = next(refs, None)
        if ref is None:
            stack.pop()
            on_path.discard(cur.id)
            safe.add(cur.id)
        elif ref != leader_id and ref not in safe:
            if ref in on_path:
                raise error
            on_path.add(ref)
            stack.append((ids[ref], iter(_refs(ids[ref]))))


def _references(t: Table, leader_id: int) -> tuple[int, int | None]:
    """``leader``: one robot number (the l-psi scheme) or two (``[i, j]``, the l-l scheme)."""
    raw = t.raw("leader", leader_id)
    if not isinstance(raw, list):
        return t.integer("leader", leader_id, minimum=1), None
    if len(raw) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) for v in raw):
        raise t.error("leader", f"expected a robot number or two, [i, j], got {describe(raw)}")
    if min(raw) < 1:
        raise t.error("leader", f"robot numbers are >= 1, got {raw}")
    if raw[0] == raw[1]:
        raise t.error("leader", f"the two reference robots must differ, got {raw}")
    return raw[0], raw[1]

"""Scenarios as data: the simulations of the paper's §4 (and users' own) in TOML files.

A scenario fixes the robots (the leader's initial pose and reference velocities
``v_1^d``, ``w_1^d``; each follower's initial pose ``tau_k``, desired state
``x_1k^d = [l^d, psi^d]`` and leader), the uncertainties (eq. 30, 31), the
timing and, optionally, controller gains. :func:`load_scenario` validates a
file into the frozen dataclass :class:`Scenario`; every problem is an
:class:`~runtime.base.errors.InputFileError` naming the file, the dotted key
(``followers[1].desired``, 0-based indices) and what is allowed. Nothing is
ever evaluated: values are TOML data.

File layout (``runtime/scenarios/line-circle.toml`` is a complete example)::

    name = "line-circle"          # default: the file's stem
    section = "4.1"               # of the paper (informational)
    title = "..."                 # informational
    model = "paper"               # generated/<model>/ to load; default "paper"
    radius = 0.05                 # robot radius r [m]; default 0.05
    duration = 20.0               # [s]; default 20
    dt = 1e-3                     # plant step [s]; default 1e-3
    controller_period = 1e-3      # T [s], a multiple of dt; default 1e-3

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
    [fuzzy]                       # optional: FuzzyConfig.from_mapping keys
    [leader_controller]           # optional: LeaderConfig fields

Numbers: wherever a real number is expected, ``{pi = k}`` means ``k * pi``
(so ``{pi = 0.75}`` is 3 pi / 4); integers are accepted as reals. A per-robot
``disturbance`` table may give only some keys; the others come from the
robot's role (``disturbance.leader`` / ``disturbance.follower``).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np

from runtime.base.errors import InputFileError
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
SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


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
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputFileError(path, "<file>", f"cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(path, "<file>", f"not UTF-8 text ({exc.reason})") from None
    return parse_scenario(text, source=path)


def parse_scenario(text: str, source: str | Path = "<string>") -> Scenario:
    """Parse TOML text into a :class:`Scenario`; ``source`` names it in errors."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            line, where = int(m.group(1)), f"line {m.group(1)}, column {m.group(2)}"
        else:  # "(at end of document)"
            line = max(1, len(text.splitlines()))
            where = f"line {line} (end of file)"
        reason = re.sub(r"\s*\(at [^)]*\)", "", msg) or "syntax error"
        err = InputFileError(source, "<syntax>", f"invalid TOML at {where}: {reason}")
        err.line = line
        raise err from None
    return _Parser(source).scenario(data)


# --------------------------------------------------------------------------- validation


def _typename(v: object) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int | float):
        return f"the number {v!r}"
    if isinstance(v, str):
        return f"the string {v!r}"
    if isinstance(v, list):
        return f"a list of {len(v)}"
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__


_REAL = "a number or {pi = k} (k times pi)"


class _Parser:
    """Validation of the TOML data; every error names ``source`` and a dotted key."""

    def __init__(self, source: str | Path) -> None:
        self.source = str(source)

    def err(self, key: str, problem: str) -> InputFileError:
        return InputFileError(self.source, key, problem)

    def keys(
        self, table: object, prefix: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()
    ) -> dict:
        if not isinstance(table, dict):
            raise self.err(prefix or "<top>", f"expected a table, got {_typename(table)}")
        for k in table:
            if k not in allowed:
                raise self.err(
                    f"{prefix}.{k}" if prefix else k,
                    f"unknown key; allowed here: {', '.join(allowed)}",
                )
        for k in required:
            if k not in table:
                raise self.err(f"{prefix}.{k}" if prefix else k, "required key is missing")
        return table

    def real(self, v: object, key: str) -> float:
        if isinstance(v, int | float) and not isinstance(v, bool):
            x = float(v)
        elif isinstance(v, dict):
            if set(v) != {"pi"}:
                bad = ", ".join(sorted(set(v) - {"pi"})) or "nothing"
                raise self.err(key, f"expected {_REAL}; the table has {bad}")
            k = v["pi"]
            if not isinstance(k, int | float) or isinstance(k, bool):
                raise self.err(f"{key}.pi", f"expected a number, got {_typename(k)}")
            x = float(k) * math.pi
        else:
            raise self.err(key, f"expected {_REAL}, got {_typename(v)}")
        if not math.isfinite(x):
            raise self.err(key, "expected a finite number")
        return x

    def positive(self, v: object, key: str) -> float:
        x = self.real(v, key)
        if x <= 0:
            raise self.err(key, f"expected {_REAL} > 0, got {x!r}")
        return x

    def integer(self, v: object, key: str, minimum: int | None = None) -> int:
        if not isinstance(v, int) or isinstance(v, bool):
            raise self.err(key, f"expected an integer, got {_typename(v)}")
        if minimum is not None and v < minimum:
            raise self.err(key, f"expected an integer >= {minimum}, got {v}")
        return v

    def string(self, v: object, key: str) -> str:
        if not isinstance(v, str):
            raise self.err(key, f"expected a string, got {_typename(v)}")
        return v

    @overload
    def vector(self, v: object, key: str, n: Literal[2], what: str) -> tuple[float, float]: ...
    @overload
    def vector(
        self, v: object, key: str, n: Literal[3], what: str
    ) -> tuple[float, float, float]: ...
    def vector(self, v: object, key: str, n: int, what: str) -> tuple[float, ...]:
        if not isinstance(v, list) or len(v) != n:
            raise self.err(key, f"expected {what}: a list of {n} values, got {_typename(v)}")
        return tuple(self.real(x, f"{key}[{j}]") for j, x in enumerate(v))

    def signal(self, v: object, key: str) -> Signal:
        if isinstance(v, dict) and set(v) != {"pi"}:
            t = self.keys(v, key, ("offset", "amplitude", "omega", "phase"), ("amplitude", "omega"))
            return Signal(
                offset=self.real(t.get("offset", 0.0), f"{key}.offset"),
                amplitude=self.real(t["amplitude"], f"{key}.amplitude"),
                omega=self.real(t["omega"], f"{key}.omega"),
                phase=self.real(t.get("phase", 0.0), f"{key}.phase"),
            )
        if not isinstance(v, int | float | dict) or isinstance(v, bool):
            raise self.err(
                key,
                f"expected {_REAL} (a constant) or a table "
                f"{{offset, amplitude, omega, phase}}, got {_typename(v)}",
            )
        return Signal.constant(self.real(v, key))

    def pi_table(self, v: object, key: str, base: ExternalDisturbance) -> ExternalDisturbance:
        t = self.keys(v, key, ("amplitude", "omega", "phase"))
        amp = base.amplitude
        if "amplitude" in t:
            a = t["amplitude"]
            if isinstance(a, list):
                amp = self.vector(a, f"{key}.amplitude", 3, "[a_x, a_y, a_theta]")
            else:
                amp = (self.real(a, f"{key}.amplitude"),) * 3
        omega = self.real(t["omega"], f"{key}.omega") if "omega" in t else base.omega
        phase = self.real(t["phase"], f"{key}.phase") if "phase" in t else base.phase
        return ExternalDisturbance(amp, omega, phase)

    def delta_pair(self, v: object, key: str) -> tuple[float, float]:
        pair = self.vector(v, key, 2, "[eps, eps'] (eq. 30)")
        if min(pair) <= -1.0:
            raise self.err(key, "entries must be > -1 (I + Delta must stay positive)")
        return pair

    def pose(self, v: object, key: str) -> tuple[float, float, float]:
        return self.vector(v, key, 3, "a pose [x, y, theta]")

    # ----------------------------------------------------------------- sections

    def scenario(self, data: dict) -> Scenario:
        top = (
            "name", "section", "title", "model", "radius", "duration", "dt",
            "controller_period", "leader", "followers", "disturbance", "delta",
            "controller", "fuzzy", "leader_controller",
        )  # fmt: skip
        self.keys(data, "", top, ("leader", "followers"))
        name = self.string(data.get("name", Path(self.source).stem), "name")
        if not _NAME_RE.match(name):
            raise self.err("name", "expected letters, digits, '-', '_' or '.'")
        model = self.string(data.get("model", "paper"), "model")
        if not _NAME_RE.match(model):
            raise self.err("model", "expected a model folder name (letters, digits, '-', '_')")
        radius = self.positive(data.get("radius", 0.05), "radius")
        duration = self.positive(data.get("duration", 20.0), "duration")
        dt = self.positive(data.get("dt", 1e-3), "dt")
        period = self.positive(data.get("controller_period", 1e-3), "controller_period")
        ratio = period / dt
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise self.err(
                "controller_period", f"must be a whole multiple of dt = {dt!r}, got {period!r}"
            )
        if duration < period:
            raise self.err("duration", "must be at least one controller period")

        dist = self.keys(data.get("disturbance", {}), "disturbance", ("leader", "follower"))
        pi_leader = PAPER_LEADER_PI
        pi_follower = PAPER_FOLLOWER_PI
        if "leader" in dist:
            pi_leader = self.pi_table(dist["leader"], "disturbance.leader", PAPER_LEADER_PI)
        if "follower" in dist:
            pi_follower = self.pi_table(dist["follower"], "disturbance.follower", PAPER_FOLLOWER_PI)

        leader = self.leader(data["leader"], pi_leader)
        followers = self.followers(data["followers"], pi_follower, leader.id, radius)

        d = self.keys(data.get("delta", {}), "delta", ("low", "high", "seed"))
        low = self.real(d.get("low", -0.15), "delta.low")
        high = self.real(d.get("high", 0.15), "delta.high")
        if low <= -1.0:
            raise self.err("delta.low", "must be > -1 (I + Delta must stay positive)")
        if high < low:
            raise self.err("delta.high", f"must be >= delta.low = {low!r}")
        delta = DeltaSpec(low, high, self.integer(d.get("seed", 0), "delta.seed", 0))

        controller = ControllerConfig.from_mapping(
            self.keys(data.get("controller", {}), "controller", _CONTROLLER_KEYS),
            source=self.source,
        )
        fuzzy = FuzzyConfig.from_mapping(
            self.keys(data.get("fuzzy", {}), "fuzzy", ("centres", "widths")), source=self.source
        )
        leader_ctl = self.leader_controller(data.get("leader_controller", {}))
        return Scenario(
            name=name,
            leader=leader,
            followers=followers,
            section=self.string(data.get("section", ""), "section"),
            title=self.string(data.get("title", ""), "title"),
            model=model,
            radius=radius,
            duration=duration,
            dt=dt,
            controller_period=period,
            delta=delta,
            controller=controller,
            fuzzy=fuzzy,
            leader_controller=leader_ctl,
            source=self.source,
        )

    def leader(self, v: object, pi: ExternalDisturbance) -> LeaderSpec:
        allowed = ("id", "pose", "v", "w", "disturbance", "delta")
        t = self.keys(v, "leader", allowed, ("pose", "v", "w"))
        pose = self.pose(t["pose"], "leader.pose")
        return LeaderSpec(
            id=self.integer(t.get("id", 1), "leader.id", 1),
            pose=pose,
            reference=Reference(
                pose, self.signal(t["v"], "leader.v"), self.signal(t["w"], "leader.w")
            ),
            disturbance=self.pi_table(t["disturbance"], "leader.disturbance", pi)
            if "disturbance" in t
            else pi,
            delta=self.delta_pair(t["delta"], "leader.delta") if "delta" in t else None,
        )

    def followers(
        self, v: object, pi: ExternalDisturbance, leader_id: int, radius: float
    ) -> tuple[FollowerSpec, ...]:
        if not isinstance(v, list) or not v:
            raise self.err(
                "followers", f"expected one or more [[followers]] tables, got {_typename(v)}"
            )
        allowed = ("id", "pose", "desired", "leader", "disturbance", "delta", "paper_x0")
        out: list[FollowerSpec] = []
        seen = {leader_id: "leader.id"}
        for j, item in enumerate(v):
            p = f"followers[{j}]"
            t = self.keys(item, p, allowed, ("id", "pose", "desired"))
            fid = self.integer(t["id"], f"{p}.id", 1)
            if fid in seen:
                raise self.err(f"{p}.id", f"robot number {fid} is already used by {seen[fid]}")
            seen[fid] = f"{p}.id"
            desired = self.vector(t["desired"], f"{p}.desired", 2, "[l^d, psi^d]")
            if desired[0] <= radius:
                raise self.err(
                    f"{p}.desired[0]",
                    f"l^d must exceed the robot radius {radius!r} (Remark 4: det G = r / l)",
                )
            out.append(
                FollowerSpec(
                    id=fid,
                    pose=self.pose(t["pose"], f"{p}.pose"),
                    desired=desired,
                    leader=self.integer(t.get("leader", leader_id), f"{p}.leader", 1),
                    disturbance=self.pi_table(t["disturbance"], f"{p}.disturbance", pi)
                    if "disturbance" in t
                    else pi,
                    delta=self.delta_pair(t["delta"], f"{p}.delta") if "delta" in t else None,
                    paper_x0=self.vector(t["paper_x0"], f"{p}.paper_x0", 2, "[l^0, psi^0]")
                    if "paper_x0" in t
                    else None,
                )
            )
        # every leader exists, and following the chain always ends at the leader
        ids = {f.id: f for f in out}
        for j, f in enumerate(out):
            key = f"followers[{j}].leader"
            if f.leader == f.id:
                raise self.err(key, "a follower cannot follow itself")
            if f.leader != leader_id and f.leader not in ids:
                known = ", ".join(str(n) for n in (leader_id, *ids))
                raise self.err(key, f"no robot number {f.leader}; robots: {known}")
            chain, cur = {f.id}, f
            while cur.leader != leader_id:
                if cur.leader in chain:
                    raise self.err(key, "leader chain has a cycle (never reaches the leader)")
                chain.add(cur.leader)
                cur = ids[cur.leader]
        return tuple(out)

    def leader_controller(self, v: object) -> LeaderConfig:
        p = "leader_controller"
        t = self.keys(v, p, ("k0", "q", "p", "phi", "k_v", "k_w", "feedforward", "den_min"))
        kw: dict[str, Any] = {}  # each value checked against its field below
        for k in ("k0", "k_v", "k_w", "den_min"):
            if k in t:
                kw[k] = self.positive(t[k], f"{p}.{k}")
        for k in ("q", "p"):
            if k in t:
                kw[k] = self.vector(t[k], f"{p}.{k}", 2, f"[{k}_1, {k}_2]")
        if "phi" in t:
            kw["phi"] = self.real(t["phi"], f"{p}.phi")
        if "feedforward" in t:
            if not isinstance(t["feedforward"], bool):
                raise self.err(f"{p}.feedforward", "expected true or false")
            kw["feedforward"] = t["feedforward"]
        try:
            return LeaderConfig(**kw)
        except ValueError as exc:
            raise self.err(p, str(exc)) from None


_CONTROLLER_KEYS = ("variant", "lambda", "kappa", "eta", "gamma", "boundary")

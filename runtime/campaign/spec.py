"""The campaign file: a Monte Carlo study of a scenario over a grid of its keys, as data.

Layout (``runtime/campaigns/robustness.toml`` is a complete example)::

    name = "robustness"                 # default: the file's stem
    scenario = "line-circle"            # a shipped name, or a path (relative to this file)
    controllers = ["ra-smc", "smc"]     # variants of runtime.control.sliding_mode.VARIANTS
    draws = 200                         # Monte Carlo draws per grid point
    seed = 0                            # the campaign's root seed
    duration = 20.0                     # optional: the scenario's duration [s]
    backend = "c"                       # "c" (default) or "python"
    plant = "mujoco"                    # optional: the scenario's plant instead ("model" or
                                        # "mujoco": MuJoCo's C API in the C loop)
    compare = ["rms_l", "rms_psi"]      # metrics of the paired win rates (lower wins)
    worst = 5                           # worst draws listed per controller in the report

    [set]                               # optional: fixed changes of every run
    "controller.kappa" = 2.0

    [vary]                              # distributions, one value per draw
    "delta" = { low = -0.3, high = 0.3 }                   # eq. (30) range, see below
    "disturbance.follower.amplitude" = { low = 0.1, high = 0.4 }   # uniform
    "leader.v" = { mean = 0.5, std = 0.05 }                # normal
    "controller.eta" = { values = [0.1, 0.2] }             # one of the values
    "initial_pose_jitter" = { position = 0.05, angle = 0.2 }

    [grid]                              # full factorial over these values
    "communication.delay" = [0.0, 0.01, 0.02, 0.05]
    "delta" = [0.1, 0.2, 0.3]           # |Delta| <= x: the range (-x, x)

    [success]                           # a run holds the formation when it completed and
    peak_l = 0.02                       # its worst follower's metric <= the bound
    peak_psi = 0.1                      # (defaults: these two)

Every key of ``[set]``, ``[vary]`` and ``[grid]`` is a dotted key of the scenario
(:mod:`runtime.campaign.overrides`), proved against the scenario's validation when the
campaign is loaded, with two names of the campaign's own:

- ``delta``: the range of eq. (30). In ``[vary]``, ``{low, high}``; in ``[grid]``, a
  number ``x`` (the range ``(-x, x)``) or ``{low, high}``. Every run draws ``Delta`` of
  each robot on it from the run's seed (:mod:`runtime.campaign.plan`); without it the
  scenario's own ``[delta]`` range is drawn per run.
- ``initial_pose_jitter``: ``{position, angle}``, ``[vary]`` only: each follower's
  initial pose moves by uniform draws on ``(-position, position)`` in x and y [m] and
  ``(-angle, angle)`` in theta [rad].

Success. A run holds the formation when it completed (no stop of
:mod:`runtime.team.stops`, no error) and, for each bound of ``[success]``, its worst
follower's metric of :func:`runtime.results.metrics.follower_metrics` is at most the bound. The
defaults: over the second half of the run, ``|l - l^d| <= 0.02 m`` and
``|psi - psi^d| <= 0.1 rad`` at every logged period (``peak_l``, ``peak_psi``).

Every mistake is one :class:`~runtime.base.errors.InputFileError` naming the file and
the key; a key the scenario does not have names it and the campaign file.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from runtime.base import paths
from runtime.base.config import Table, describe, read_toml
from runtime.base.errors import InputFileError
from runtime.base.paths import shipped_or_path
from runtime.campaign.overrides import apply, check_keys, scenario_of
from runtime.control.sliding_mode import VARIANTS
from runtime.results.metrics import follower_metrics
from runtime.scenario.spec import scenario_path
from runtime.sim.simulate import BACKENDS
from runtime.team.log import SimulationLog, row_buffers

#: Folder of the campaign files shipped with the runtime.
CAMPAIGNS_DIR = paths.RUNTIME_DIR / "campaigns"
#: The campaign's own names in ``[vary]`` / ``[grid]`` (module docstring).
DELTA = "delta"
JITTER = "initial_pose_jitter"
DEFAULT_SUCCESS = {"peak_l": 0.02, "peak_psi": 0.1}
DEFAULT_COMPARE = ("rms_l", "rms_psi")
#: Most runs one campaign may plan (grid points x draws x controllers).
MAX_RUNS = 10_000_000

_TOP = (
    "name", "scenario", "controllers", "draws", "seed", "duration", "backend", "compare",
    "worst", "set", "vary", "grid", "success", "plant",
)  # fmt: skip


@dataclass(frozen=True)
class Distribution:
    """One ``[vary]`` entry: ``uniform`` (low, high), ``normal`` (mean, std), ``choice``
    (values), ``range`` (the eq. 30 range of ``delta``: low, high) or ``jitter``
    (position, angle)."""

    kind: str
    params: tuple

    def sample(self, rng: np.random.Generator) -> object:
        """One value (``range`` and ``jitter`` are drawn by the plan, not here)."""
        if self.kind == "uniform":
            return float(rng.uniform(self.params[0], self.params[1]))
        if self.kind == "normal":
            return float(rng.normal(self.params[0], self.params[1]))
        if self.kind == "choice":
            return self.params[int(rng.integers(len(self.params)))]
        raise ValueError(f"{self.kind} is drawn by the plan")

    def corners(self) -> tuple[object, ...]:
        """Values that stand for the distribution when its key is checked."""
        if self.kind == "uniform":
            return self.params
        if self.kind == "normal":
            return (self.params[0],)
        return self.params


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file (module docstring)."""

    name: str
    source: str
    scenario_source: str
    #: The scenario file's data with ``duration`` and ``[set]`` applied.
    base: dict
    controllers: tuple[str, ...]
    draws: int
    seed: int
    backend: str
    vary: dict[str, Distribution] = field(default_factory=dict)
    grid: dict[str, tuple] = field(default_factory=dict)
    success: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_SUCCESS))
    compare: tuple[str, ...] = DEFAULT_COMPARE
    worst: int = 5
    text: str = ""
    #: The plant of every run ("model", "mujoco"), None: the scenario's own.
    plant: str | None = None

    @property
    def scenario_name(self) -> str:
        return str(self.base.get("name", Path(self.scenario_source).stem))

    @property
    def n_points(self) -> int:
        return math.prod(len(v) for v in self.grid.values())

    @property
    def n_runs(self) -> int:
        return self.n_points * self.draws * len(self.controllers)


def campaign_names() -> list[str]:
    """Names of the campaigns shipped in ``runtime/campaigns/``."""
    return sorted(p.stem for p in CAMPAIGNS_DIR.glob("*.toml"))


def campaign_path(name_or_path: str | Path) -> Path:
    """A bare name (``robustness``) in ``runtime/campaigns/``, else a file path."""
    return shipped_or_path(name_or_path, CAMPAIGNS_DIR, "campaign")


def metric_names() -> tuple[str, ...]:
    """The metrics of :func:`runtime.results.metrics.follower_metrics`, by name (from a log of two
    samples at rest)."""
    log = SimulationLog.from_rows(
        row_buffers(2, 2, 1),
        period=1.0,
        robot_ids=(1, 2),
        follower_ids=(2,),
        leader_index=(0,),
        desired=np.array([[1.0, 0.0]]),
        controller="smc",
        scenario="probe",
        radius=0.05,
        delta=np.zeros((2, 2)),
    )
    with np.errstate(all="ignore"):
        return tuple(follower_metrics(log))


def load_campaign(name_or_path: str | Path) -> Campaign:
    """Load and validate a campaign file by bare name or path (module docstring)."""
    path = campaign_path(name_or_path)
    text, data = read_toml(path)
    return parse_campaign(data, str(path), text=text, base_dir=path.parent)


def _scenario_file(ref: str, base_dir: Path) -> Path:
    bare = not ("/" in ref or "\\" in ref or ref.endswith(".toml"))
    return scenario_path(ref) if bare else (base_dir / ref)


def parse_campaign(data: dict, source: str, *, text: str = "", base_dir: Path) -> Campaign:
    """Validate the parsed campaign file ``data`` (``source`` names it in errors)."""
    top = Table(data, source, allowed=_TOP, required=("scenario", "controllers", "draws"))
    ref = top.string("scenario")
    try:
        spath = _scenario_file(ref, base_dir)
    except InputFileError as exc:
        raise top.error("scenario", f"{ref!r}: {exc.problem}") from None
    if not spath.is_file():
        raise top.error("scenario", f"no scenario file {spath}")
    _, sdata = read_toml(spath)
    ssource = str(spath)
    controllers = _controllers(top)
    draws = top.integer("draws", minimum=1)
    seed = top.integer("seed", 0, minimum=0)
    backend = top.choice("backend", BACKENDS, "c")
    plant = top.choice("plant", ("model", "mujoco")) if "plant" in top else None
    if plant == "mujoco" and backend not in ("python", "c"):
        raise top.error("plant", 'plant = "mujoco" runs on backend = "c" or "python"')
    fixed: dict[str, object] = {}
    if "duration" in top:
        fixed["duration"] = top.number("duration", above=0.0)
    fixed |= dict(_free_table(top, "set").data)
    check_keys(sdata, ssource, [("set", k, {k: v}) for k, v in fixed.items()], source)
    base = apply(sdata, fixed)
    scenario_of(base, ssource)
    vary = _vary(top)
    grid = _grid(top)
    both = sorted(set(vary) & set(grid))
    if both:
        raise top.error(f"grid.{both[0]}", "is also in [vary]: a key is drawn or gridded")
    trials: list[tuple[str, str, dict[str, object]]] = []
    for key, dist in vary.items():
        if dist.kind in ("jitter", "range"):
            continue
        for value in dist.corners():
            trials.append(("vary", key, {key: value}))
    for key, values in grid.items():
        for value in values:
            trials.append(("grid", key, {key: value}))
    if DELTA in vary:
        low, high = vary[DELTA].params
        trials.append(("vary", DELTA, {"delta.low": low, "delta.high": high}))
    check_keys(base, ssource, [(t, k, _expand(v)) for t, k, v in trials], source)
    metrics = set(metric_names())
    success = _bounds(top, metrics)
    compare = _compare(top, metrics)
    campaign = Campaign(
        name=_path_component(top, Path(source).stem),
        source=source,
        scenario_source=ssource,
        base=base,
        controllers=controllers,
        draws=draws,
        seed=seed,
        backend=backend,
        vary=vary,
        grid=grid,
        success=success,
        compare=compare,
        worst=top.integer("worst", 5, minimum=0),
        plant=plant,
        text=text,
    )
    if campaign.n_runs > MAX_RUNS:
        raise top.error("draws", f"plans {campaign.n_runs} runs; at most {MAX_RUNS}")
    return campaign


def _expand(values: dict[str, object]) -> dict[str, object]:
    """The campaign's ``delta`` range as the scenario's ``delta.low`` / ``delta.high``."""
    out: dict[str, object] = {}
    for key, value in values.items():
        if key == DELTA:
            low, high = delta_range(value)
            out |= {"delta.low": low, "delta.high": high}
        else:
            out[key] = value
    return out


def delta_range(value: object) -> tuple[float, float]:
    """A ``[grid] delta`` value (checked by the loader): ``x`` -> ``(-x, x)``, ``(low, high)``."""
    if isinstance(value, tuple):
        return float(value[0]), float(value[1])
    x = float(value)  # type: ignore[arg-type]
    return -x, x


def _controllers(top: Table) -> tuple[str, ...]:
    raw = top.raw("controllers")
    if not isinstance(raw, list) or not raw:
        raise top.error("controllers", f"expected a non-empty list of names, got {describe(raw)}")
    out = []
    for j, name in enumerate(raw):
        if name not in VARIANTS:
            raise top.error(
                f"controllers[{j}]",
                f"{describe(name)} is no controller; one of {', '.join(VARIANTS)}",
            )
        if name in out:
            raise top.error(f"controllers[{j}]", f"{name!r} is listed twice")
        out.append(name)
    return tuple(out)


#: a campaign's name is one path component of its results folder (``campaign-<name>``)
_NAME = re.compile(r"[^./\\\x00-\x1f\x7f][^/\\\x00-\x1f\x7f]{0,99}")


def _path_component(top: Table, default: str) -> str:
    """``name``: one path component (no ``/``, ``\\``, control character or leading dot,
    at most 100 characters), so that ``results/campaign-<name>`` stays in ``results/``."""
    what = "a name of one path component (no '/', no leading '.', at most 100 characters)"
    return top.string("name", default, pattern=_NAME, what=what)


def _free_table(top: Table, name: str) -> Table:
    """The optional table ``name`` whose keys are the user's (dotted scenario keys)."""
    raw = top.raw(name, {})
    return top.table(name, allowed=tuple(raw) if isinstance(raw, dict) else ())


def _vary(top: Table) -> dict[str, Distribution]:
    vt = _free_table(top, "vary")
    out: dict[str, Distribution] = {}
    for key in vt.data:
        value = vt.raw(key)
        if not isinstance(value, dict):
            raise vt.error(
                key,
                "expected a table {low, high}, {mean, std} or {values}, got " + describe(value),
            )
        if key == JITTER:
            t = vt.table(key, allowed=("position", "angle"))
            out[key] = Distribution(
                "jitter",
                (t.number("position", 0.0, at_least=0.0), t.number("angle", 0.0, at_least=0.0)),
            )
        elif key == DELTA:
            t = vt.table(key, allowed=("low", "high"), required=("low", "high"))
            low, high = t.number("low", above=-1.0), t.number("high")
            if high < low:
                raise t.error("high", f"must be >= low = {low!r}")
            out[key] = Distribution("range", (low, high))
        elif "values" in value:
            t = vt.table(key, allowed=("values",))
            values = t.raw("values")
            if not isinstance(values, list) or not values:
                raise t.error("values", f"expected a non-empty list, got {describe(values)}")
            out[key] = Distribution("choice", tuple(values))
        elif "mean" in value:
            t = vt.table(key, allowed=("mean", "std"), required=("mean", "std"))
            out[key] = Distribution("normal", (t.number("mean"), t.number("std", at_least=0.0)))
        else:
            t = vt.table(key, allowed=("low", "high"), required=("low", "high"))
            low, high = t.number("low"), t.number("high")
            if high < low:
                raise t.error("high", f"must be >= low = {low!r}")
            out[key] = Distribution("uniform", (low, high))
    return out


def _grid(top: Table) -> dict[str, tuple]:
    gt = _free_table(top, "grid")
    out: dict[str, tuple] = {}
    for key in gt.data:
        values = gt.raw(key)
        if not isinstance(values, list) or not values:
            raise gt.error(key, f"expected a non-empty list of values, got {describe(values)}")
        if key == JITTER:
            raise gt.error(key, "is drawn per draw: put it in [vary]")
        if key == DELTA:
            ranges: list[object] = []
            for j, v in enumerate(values):
                item = f"{key}[{j}]"
                if isinstance(v, dict):
                    t = Table(
                        v,
                        gt.source,
                        gt.key(item),
                        allowed=("low", "high"),
                        required=("low", "high"),
                    )
                    ranges.append((t.number("low", above=-1.0), t.number("high")))
                elif isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v < 1:
                    ranges.append(float(v))
                else:
                    raise gt.error(
                        item, f"expected a number in [0, 1) or {{low, high}}, got {describe(v)}"
                    )
            values = ranges
        if len(set(map(repr, values))) != len(values):
            raise gt.error(key, "lists a value twice")
        out[key] = tuple(values)
    return out


def _bounds(top: Table, metrics: set[str]) -> dict[str, float]:
    raw = top.raw("success", None)
    if raw is None:
        return dict(DEFAULT_SUCCESS)
    t = top.table("success", allowed=sorted(metrics))
    return {k: t.number(k, at_least=0.0) for k in t.data}


def _compare(top: Table, metrics: set[str]) -> tuple[str, ...]:
    raw = top.raw("compare", list(DEFAULT_COMPARE))
    if not isinstance(raw, list) or not raw:
        raise top.error("compare", f"expected a non-empty list of metrics, got {describe(raw)}")
    for j, name in enumerate(raw):
        if name not in metrics:
            raise top.error(
                f"compare[{j}]",
                f"{describe(name)} is no metric; one of {', '.join(sorted(metrics))}",
            )
    return tuple(raw)

"""The runs of a campaign: grid points, draws, seeds and the scenario of every draw.

Grid. The grid points are the full factorial of ``[grid]`` in the file's key order,
the last key fastest; point ``g`` is their 0-based rank (one point, ``g = 0``, without
a grid).

Seeds. Draw ``d`` of grid point ``g`` owns ``SeedSequence(seed, spawn_key=(g, d))``,
the ``d``-th child of the ``g``-th child of ``SeedSequence(seed).spawn`` (the same
sequence): it depends on ``(seed, g, d)`` only, never on the worker or on the order in
which runs end, so a campaign gives the same rows on 1, 2 or 50 workers. From it:

- the run's ``seed`` (:func:`run_seed`), the scenario's ``delta.seed``: eq. (30) draws
  each robot's ``Delta`` from ``(seed, robot number)`` (:mod:`runtime.scenario.disturbances`), so
  ``formation simulate <scenario> --seed <seed>`` re-draws the same ``Delta``. It is
  ``(a * (g * 2^31 + d) + b) mod 2^63``, ``a`` odd and ``b`` drawn from
  ``SeedSequence(seed)``: a one-to-one map of ``(g, d)``, so two draws of a campaign
  never share a seed (a hash of ``(g, d)`` cut to 31 bits did, once in ~60 000 draws,
  and two draws with the same scenario text were one row);
- a generator on its first child that draws the ``[vary]`` values in the sorted order
  of their keys, then the initial-pose jitter of each follower (x, y, theta).

Pairs. Every controller of the campaign runs the same draw: one :class:`Draw` is one
scenario, run once per controller, and the comparisons of :mod:`runtime.campaign.summary`
are paired by ``(g, d)``.

Run key. Each run is named by the SHA-256 of its scenario text, its controller and the
fingerprint of the simulator's code (:func:`code_fingerprint`): resuming reuses a row
exactly when the same code would compute it again.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from runtime.base.key_sources import sources_digest
from runtime.base.paths import display_path, project_files
from runtime.campaign.overrides import apply
from runtime.campaign.spec import DELTA, JITTER, Campaign, delta_range
from runtime.campaign.toml_text import dumps
from runtime.sim import registry

#: The modules whose code decides a run's numbers: the worker and every backend (loaded by
#: name, :mod:`runtime.sim.registry`), with what they import and render
#: (:func:`runtime.base.key_sources.key_sources`); and the generated models' manifests.
#: Hashed into every run key.
CODE_ROOTS = ("runtime.campaign.worker", *registry.modules())
MODEL_FILES = "generated/*/manifest.json"


def code_fingerprint() -> str:
    """SHA-256 (16 hex digits) of :data:`CODE_ROOTS`' sources and :data:`MODEL_FILES`."""
    h = hashlib.sha256(sources_digest(CODE_ROOTS).encode() + b"\0")
    for path in project_files(MODEL_FILES):
        h.update(display_path(path).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class Draw:
    """One draw of one grid point: its scenario text and what was sampled."""

    point: int
    draw: int
    seed: int
    #: grid values and sampled values, by dotted key (columns of runs.parquet)
    values: dict[str, object]
    scenario_text: str

    def run_key(self, controller: str, code: str) -> str:
        h = hashlib.sha256(f"{code}\0{controller}\0".encode() + self.scenario_text.encode())
        return h.hexdigest()[:32]


def grid_points(campaign: Campaign) -> list[dict[str, object]]:
    """The grid points in rank order: ``[{dotted key: value}]`` (``[{}]`` without a grid)."""
    keys = list(campaign.grid)
    return [
        dict(zip(keys, combo, strict=True)) for combo in itertools.product(*campaign.grid.values())
    ]


def point_label(point: dict[str, object]) -> str:
    """``communication.delay=0.01, delta=0.2`` (``all`` for the single point)."""
    return ", ".join(f"{k}={_shown(v)}" for k, v in point.items()) or "all"


def _shown(value: object) -> str:
    if isinstance(value, tuple):
        return f"({value[0]:g}, {value[1]:g})"
    return f"{value:g}" if isinstance(value, float) else str(value)


#: Bits of a run's seed (an int64 column of runs.parquet, a TOML integer).
SEED_BITS = 63
#: Draws of one grid point and grid points that :func:`run_seed` maps one-to-one.
MAX_DRAWS, MAX_POINTS = 2**31, 2**32


def draw_seed(campaign_seed: int, point: int, draw: int) -> np.random.SeedSequence:
    """The seed sequence of draw ``draw`` of grid point ``point`` (module docstring)."""
    return np.random.SeedSequence(campaign_seed, spawn_key=(point, draw))


def run_seed(campaign_seed: int, point: int, draw: int) -> int:
    """The ``delta.seed`` of draw ``draw`` of grid point ``point``: a one-to-one map of
    ``(point, draw)`` onto ``[0, 2^63)`` keyed by the campaign's seed (module docstring)."""
    if not (0 <= draw < MAX_DRAWS and 0 <= point < MAX_POINTS):
        raise ValueError(f"draw {draw} of grid point {point}: out of the seeds' range")
    a, b = (int(v) for v in np.random.SeedSequence(campaign_seed).generate_state(2, np.uint64))
    mask = (1 << SEED_BITS) - 1
    return ((a | 1) * (point * MAX_DRAWS + draw) + b) & mask


def make_draw(campaign: Campaign, point: int, values: dict[str, object], draw: int) -> Draw:
    """Draw ``draw`` of grid point ``point`` (whose grid values are ``values``)."""
    ss = draw_seed(campaign.seed, point, draw)
    seed = run_seed(campaign.seed, point, draw)
    rng = np.random.default_rng(ss.spawn(1)[0])
    changes: dict[str, object] = {"delta.seed": seed}
    shown: dict[str, object] = {}
    for key, value in values.items():
        if key == DELTA:
            low, high = delta_range(value)
            changes |= {"delta.low": low, "delta.high": high}
            shown[key] = high if isinstance(value, float) else _shown(value)
        else:
            changes[key] = value
            shown[key] = value
    for key in sorted(campaign.vary):
        dist = campaign.vary[key]
        if dist.kind == "range":
            changes |= {"delta.low": dist.params[0], "delta.high": dist.params[1]}
        elif dist.kind != "jitter":
            changes[key] = shown[key] = dist.sample(rng)
    data = apply(campaign.base, changes)
    if JITTER in campaign.vary:
        position, angle = campaign.vary[JITTER].params
        for follower in data.get("followers", []):
            fid = follower.get("id")
            dx, dy = rng.uniform(-position, position, size=2)
            dth = rng.uniform(-angle, angle)
            follower["pose"] = _jittered(follower["pose"], float(dx), float(dy), float(dth))
            for name, v in (("x", dx), ("y", dy), ("theta", dth)):
                shown[f"{JITTER}.f{fid}.{name}"] = float(v)
    data["name"] = campaign.scenario_name
    return Draw(point, draw, seed, shown, dumps(data))


def _jittered(pose: list, dx: float, dy: float, dth: float) -> list:
    """``pose + (dx, dy, dtheta)``; an entry ``{pi = k}`` becomes its number."""

    def num(v: object) -> float:
        if isinstance(v, dict):
            return float(v["pi"]) * math.pi
        return float(v)  # type: ignore[arg-type]

    return [num(pose[0]) + dx, num(pose[1]) + dy, num(pose[2]) + dth]


def draws(campaign: Campaign) -> Iterator[Draw]:
    """Every draw of the campaign, grid point by grid point."""
    for g, values in enumerate(grid_points(campaign)):
        for d in range(campaign.draws):
            yield make_draw(campaign, g, values, d)

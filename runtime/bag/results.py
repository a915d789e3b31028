"""The bags and the Foxglove layout of a results folder's runs.

``formation simulate --bag`` calls :func:`write_bags` on its results folder once the
logs are written (inside the folder's staging copy, so the manifest lists the bags);
``formation bag RESULTS_DIR`` reads the ``log-<controller>.npz`` of a folder written
earlier and writes them into a folder of its own. One run gives ``run.mcap``; several
(``--controller all``) give ``run-<controller>.mcap`` each. ``foxglove-layout.json``
lies beside them.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from runtime.bag.layout import foxglove_layout
from runtime.bag.writer import ROSBAGS_REQUIREMENT, write_bag
from runtime.base.errors import FormationError
from runtime.team.log import SimulationLog

BAG_REQUIREMENT = ROSBAGS_REQUIREMENT
LAYOUT = "foxglove-layout.json"


def bag_name(controller: str, several: bool) -> str:
    return f"run-{controller}.mcap" if several else "run.mcap"


def read_logs(folder: Path) -> dict[str, SimulationLog]:
    """The runs of a results folder: ``{controller: log}`` from its ``log-*.npz``."""
    paths = sorted(Path(folder).glob("log-*.npz"))
    if not paths:
        raise FormationError(f"{folder}: no log-<controller>.npz (a `formation simulate` folder)")
    return {p.stem.removeprefix("log-"): SimulationLog.from_npz(p) for p in paths}


def write_bags(logs: Mapping[str, SimulationLog], out: Path) -> dict[str, dict[str, int]]:
    """``run.mcap`` (or one ``run-<controller>.mcap`` per run) and ``foxglove-layout.json``
    into ``out``; returns the messages per topic of every bag, by file name."""
    if not logs:
        raise FormationError("no runs to write as a bag")
    several = len(logs) > 1
    counts = {}
    for controller, log in logs.items():
        name = bag_name(controller, several)
        counts[name] = write_bag(log, out / name)
    first = next(iter(logs.values()))
    layout = foxglove_layout(
        [int(n) for n in first.robot_ids], [int(n) for n in first.follower_ids]
    )
    (out / LAYOUT).write_text(json.dumps(layout, indent=2) + "\n", encoding="utf-8")
    return counts

"""``formation bag``: ROS 2 bags (MCAP) and a Foxglove layout of runs already written."""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

from runtime.bag.results import read_logs, write_bags
from runtime.base.owned_dir import owned_dir
from runtime.base.paths import display_path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "results",
        type=Path,
        metavar="RESULTS_DIR",
        help="a folder written by `formation simulate` (its log-<controller>.npz)",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output folder (default: RESULTS_DIR/bag); replaced as a whole, only if "
        "formation wrote everything in it",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace --out even when it holds files formation did not write",
    )
    p.add_argument("--json", action="store_true", help="print the messages per topic as JSON")


def run(args: argparse.Namespace) -> int:
    logs = read_logs(args.results)
    out = args.out or args.results / "bag"
    command = shlex.join(["formation", "bag", str(args.results)])
    with owned_dir(out, command=command, force=args.force) as staging:
        counts = write_bags(logs, staging)
    if args.json:
        print(json.dumps({"out": display_path(out), "bags": counts}, indent=2, sort_keys=True))
        return 0
    for name, topics in counts.items():
        print(
            f"{display_path(out / name)}: {sum(topics.values())} messages on {len(topics)} topics"
        )
    print(f"Foxglove layout: {display_path(out / 'foxglove-layout.json')}")
    return 0

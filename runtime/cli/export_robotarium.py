"""``formation export-robotarium``: a scenario as an experiment folder for the Robotarium."""

from __future__ import annotations

import argparse
import json
import shlex

from runtime.base.paths import display_path
from runtime.cli.export_py import add_output_arguments
from runtime.export.robotarium import export_robotarium


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario",
        metavar="SCENARIO|PATH",
        help="a scenario that fits the testbed (a first-order model, the controller at "
        "0.033 s, the leader within the wheel limit, the formation inside the arena), "
        "e.g. robotarium-line-circle",
    )
    p.add_argument(
        "--barriers",
        action="store_true",
        help="turn the Robotarium's barrier certificates on by default in main.py",
    )
    add_output_arguments(p)


def run(args: argparse.Namespace) -> int:
    parts = ["formation", "export-robotarium", str(args.scenario)]
    if args.barriers:
        parts.append("--barriers")
    result = export_robotarium(
        args.scenario,
        args.out,
        barriers=args.barriers,
        command=shlex.join([*parts, "--out", "DIR"]),
        force=args.force,
    )
    if args.json:
        print(
            json.dumps(
                {
                    "out": display_path(result.out_dir),
                    "scenario": result.scenario,
                    "model": result.model,
                    "files": list(result.files),
                    "steps": result.steps,
                    "barriers": result.barriers,
                },
                indent=2,
            )
        )
        return 0
    print(
        f"exported scenario {result.scenario} (model {result.model}, {result.steps} steps of "
        f"0.033 s) to {display_path(result.out_dir)}; run it with `python main.py` there"
    )
    return 0

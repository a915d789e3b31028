"""``formation simulate --plant robotarium``: the scenario's experiment on the Robotarium's
simulator, our controller in the loop (:mod:`runtime.export.robotarium_run`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.base.owned_dir import owned_dir
from runtime.base.paths import display_path
from runtime.export.robotarium_run import run_in_own_process
from runtime.scenario.spec import load_scenario

#: The record's name in the output folder (that of the exported experiment's).
RECORD = "formation_record.npz"


def run_robotarium_plant(args: argparse.Namespace, command: str) -> int:
    """Run it, write ``RECORD`` into the output folder, print the RMS errors; 1 when the
    simulator's checks stopped the run."""
    given = [
        flag
        for flag, value in (
            ("--model", args.model),
            ("--duration", args.duration),
            ("--dt", args.dt),
            ("--seed", args.seed),
            ("--animate", args.animate),
        )
        if value
    ]
    if args.backend != "python":
        given.append("--backend")
    if args.controller not in ("all", load_scenario(args.scenario).controller.variant):
        given.append("--controller")
    if given:
        raise FormationError(
            f"--plant robotarium runs the scenario's experiment as exported (its model, "
            f"controller, 0.033 s steps): leave out {', '.join(given)}"
        )
    sc = load_scenario(args.scenario)
    out = args.out or Path("results") / f"{sc.name}-robotarium"
    with owned_dir(out, command=command, force=args.force) as staging:
        summary = run_in_own_process(args.scenario, staging / RECORD, barriers=args.barriers)
    summary["record"] = display_path(out / RECORD)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for k, fid in enumerate(sc.follower_ids):
            print(
                f"{sc.controller.variant:<11} follower {fid}: RMS e_l "
                f"{summary['rms_e_l'][k]:.3e} m (second half, Robotarium simulator)"
            )
        for line in summary["summary"][:-1]:
            print(f"  {line}")
        print(f"record in {summary['record']}")
    if summary["stop"]:
        print(f"formation simulate: stopped: {summary['stop']}", file=sys.stderr)
        return 1
    return 0

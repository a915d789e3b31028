"""``formation compare-run``: a Robotarium run's record beside our simulation of its scenario."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from runtime.export.robotarium_record import compare_run


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "record",
        type=Path,
        metavar="FILE",
        help="formation_record.npz of an exported experiment (testbed or simulator) or of "
        "`formation simulate --plant robotarium`",
    )
    p.add_argument("scenario", metavar="SCENARIO|PATH", help="the scenario the run is of")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")


def run(args: argparse.Namespace) -> int:
    cmp = compare_run(args.record, args.scenario)
    if args.json:
        print(json.dumps(dataclasses.asdict(cmp), indent=2))
        return 0
    print(
        f"scenario {cmp.scenario}: {cmp.steps} steps recorded; RMS over the second half "
        "(record | our simulation)"
    )
    for k, fid in enumerate(cmp.follower_ids):
        print(
            f"  follower {fid}: e_l {cmp.record_rms_l[k]:.3e} | {cmp.sim_rms_l[k]:.3e} m, "
            f"e_psi {cmp.record_rms_psi[k]:.3e} | {cmp.sim_rms_psi[k]:.3e} rad"
        )
    print(
        f"  refused controller steps {cmp.refused}, steps with a wheel-limited command "
        f"{cmp.wheel_limited}"
    )
    return 0

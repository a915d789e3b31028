"""``formation export-fmu``: an FMI co-simulation FMU of the follower controller or a plant."""

from __future__ import annotations

import argparse
import json
import shlex
import time
from pathlib import Path

from runtime.base.paths import display_path
from runtime.cli.models import resolve
from runtime.export.fmu import export_fmu
from runtime.scenario.spec import load_scenario


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model",
        metavar="NAME|PATH",
        help="the controller's model: a shipped name, a model file or a folder written by "
        "`formation generate --out` (default: the scenario's); any scheme and order",
    )
    p.add_argument(
        "--scenario",
        metavar="NAME|PATH",
        help="scenario whose gains, memberships, period and radius become the controller "
        "FMU's parameter defaults (default: line-circle, ll-triangle for an l-l model)",
    )
    p.add_argument(
        "--plant",
        metavar="SCENARIO|PATH",
        help="write the plant FMU of this scenario's team instead (eq. 3, RK4 inside doStep)",
    )
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default: 2)")
    p.add_argument(
        "--fmi-headers",
        type=Path,
        metavar="DIR",
        help="folder of the FMI headers to build against (default: the installed fmpy's)",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="output folder for <modelIdentifier>.fmu: new, empty or an earlier export left "
        "as formation wrote it (replaced as a whole)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace --out even when it holds files formation did not write",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _command(args: argparse.Namespace) -> str:
    parts = ["formation", "export-fmu", "--fmi", str(args.fmi)]
    for flag, value in (("--model", args.model), ("--scenario", args.scenario),
                        ("--plant", args.plant)):  # fmt: skip
        if value:
            parts += [flag, str(value)]
    parts += ["--out", "DIR"]
    return shlex.join(parts)


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    for sc in (args.scenario, args.plant):
        if sc is not None:  # its model generated first, when a model file
            resolve(load_scenario(sc).model)
    result = export_fmu(
        args.out,
        fmi=args.fmi,
        model=resolve(args.model) if args.model else None,
        scenario=args.scenario,
        plant=args.plant,
        headers=args.fmi_headers,
        command=_command(args),
        force=args.force,
    )
    seconds = time.perf_counter() - start
    if args.json:
        print(
            json.dumps(
                {
                    "fmu": display_path(result.fmu),
                    "kind": result.kind,
                    "fmi": result.fmi,
                    "model_identifier": result.model_identifier,
                    "scenario": result.scenario,
                    "variables": result.n_variables,
                    "seconds": round(seconds, 3),
                },
                indent=2,
            )
        )
        return 0
    print(
        f"exported the {result.kind} FMU (FMI {result.fmi}.0 co-simulation, "
        f"{result.n_variables} variables) to {display_path(result.fmu)} in {seconds:.1f} s"
    )
    return 0

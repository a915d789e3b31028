"""``formation export-py``: the follower controller as one Python module needing only NumPy."""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

from runtime.base.paths import display_path
from runtime.cli.models import resolve
from runtime.export.py_export import export_py
from runtime.scenario.spec import load_scenario


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model",
        metavar="NAME|PATH",
        help="the model: a shipped name, a model file or a folder written by `formation "
        "generate --out` (default: the scenario's); any scheme and order",
    )
    p.add_argument(
        "--scenario",
        metavar="NAME|PATH",
        help="scenario whose gains, memberships, period and radius are baked in "
        "(default: line-circle, ll-triangle for an l-l model)",
    )
    add_output_arguments(p)


def add_output_arguments(p: argparse.ArgumentParser) -> None:
    """``--out DIR`` (required), ``--force`` and ``--json`` of an export command."""
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="output folder: new, empty or an earlier export (replaced as a whole)",
    )
    p.add_argument(
        "--force", action="store_true", help="replace --out even when it holds foreign files"
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    if args.scenario is not None:
        resolve(load_scenario(args.scenario).model)
    parts = ["formation", "export-py"]
    if args.model:
        parts += ["--model", args.model]
    if args.scenario:
        parts += ["--scenario", str(args.scenario)]
    result = export_py(
        args.out,
        model=resolve(args.model) if args.model else None,
        scenario=args.scenario,
        command=shlex.join([*parts, "--out", "DIR"]),
        force=args.force,
    )
    if args.json:
        print(
            json.dumps(
                {
                    "out": display_path(result.out_dir),
                    "model": result.model,
                    "scenario": result.scenario,
                    "module": result.module,
                    "files": list(result.files),
                },
                indent=2,
            )
        )
        return 0
    print(
        f"exported the follower controller (model {result.model}, scenario "
        f"{result.scenario}) as {result.module}.py to {display_path(result.out_dir)}"
    )
    return 0

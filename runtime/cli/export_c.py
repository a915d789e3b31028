"""``formation export-c``: the follower controller as a self-contained embedded C library."""

from __future__ import annotations

import argparse
import json
import shlex
import time
from pathlib import Path

from runtime.base.paths import display_path
from runtime.cli.models import resolve
from runtime.export import REALS, export_c
from runtime.model.reference import shipped_models
from runtime.pil.firmware import TARGETS
from runtime.scenario.spec import load_scenario


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model",
        metavar="NAME|PATH",
        help=f"the model: a shipped name ({', '.join(shipped_models())}), a model file "
        "(generated on first use into the user cache) or a folder written by `formation "
        "generate --out` (default: the scenario's, paper); it replaces the scenario's model, "
        "as in `formation simulate --model`; any scheme and order (an l-l model takes "
        "ll-triangle's gains by default)",
    )
    p.add_argument(
        "--scenario",
        metavar="NAME|PATH",
        help="scenario whose controller gains, memberships, period and radius become "
        "fsmc_default_config (default: line-circle)",
    )
    p.add_argument(
        "--real",
        choices=REALS,
        default="double",
        help="C floating-point type (default: double; float for a single-precision FPU)",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="output folder: new, empty or an earlier export left as formation "
        "wrote it (replaced as a whole)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace --out even when it holds files formation did not write",
    )
    p.add_argument(
        "--no-verify",
        action="store_true",
        help="do not build the export and run its self-test before writing it",
    )
    p.add_argument(
        "--target",
        choices=TARGETS,
        metavar="MACHINE",
        help="also write a bare-metal processor-in-the-loop firmware for this QEMU board "
        f"({', '.join(TARGETS)}; see docs/targets.md), and give the Makefile and the "
        "CMake toolchain file its core's flags",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _command(args: argparse.Namespace) -> str:
    parts = ["formation", "export-c"]
    if args.model:
        parts += ["--model", args.model]
    if args.scenario:
        parts += ["--scenario", str(args.scenario)]
    parts += ["--real", args.real]
    if args.target:
        parts += ["--target", args.target]
    parts += ["--out", "DIR"]
    return shlex.join(parts)


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    if args.scenario is not None:  # its model generated first, when a model file
        resolve(load_scenario(args.scenario).model)
    result = export_c(
        args.out,
        model=resolve(args.model) if args.model else None,
        scenario=args.scenario,
        real=args.real,
        verify=not args.no_verify,
        command=_command(args),
        force=args.force,
        target=args.target,
    )
    seconds = time.perf_counter() - start
    if args.json:
        print(
            json.dumps(
                {
                    "out": display_path(result.out_dir),
                    "model": result.model,
                    "scenario": result.scenario,
                    "real": result.real,
                    "files": list(result.files),
                    "sizeof": result.sizes,
                    "verified": result.verified,
                    "target": args.target,
                    "seconds": round(seconds, 3),
                },
                indent=2,
            )
        )
        return 0
    print(
        f"exported the follower controller ({result.real}, model {result.model}, "
        f"scenario {result.scenario}) to {display_path(result.out_dir)} in {seconds:.1f} s"
    )
    print(
        f"  {len(result.files)} files; sizeof(fsmc_controller) = "
        f"{result.sizes['fsmc_controller']} bytes"
    )
    if result.verified:
        last = [ln for ln in result.selftest_output.splitlines() if ln.strip()]
        print(f"  self-test: {last[-1] if last else 'passed'}")
    else:
        print("  not verified (--no-verify)")
    return 0

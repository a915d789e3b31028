"""``formation check``: re-derive eq. (7) for a model file and audit the paper."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from derive.check import run_check, summary_lines
from derive.model_file import load_model
from derive.report import report_text
from runtime.base.progress import Steps
from runtime.base.report_file import check_report_target, write_report


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model",
        default="paper",
        metavar="NAME|PATH",
        help="model name in derive/models/ or a path to a model file (default: paper)",
    )
    p.add_argument("--json", action="store_true", help="print the audit as JSON")
    p.add_argument(
        "--strict",
        action="store_true",
        help="also exit non-zero when a printed term differs from the derivation",
    )
    p.add_argument(
        "--report",
        metavar="FILE",
        type=Path,
        help="also write the derivation report (Markdown) to FILE (an existing FILE only if "
        "formation wrote it, unless --force)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="let --report replace a file formation did not write",
    )


def run(args: argparse.Namespace) -> int:
    spec = load_model(args.model)
    if args.report:  # fail before the derivation, not after it
        check_report_target(args.report, force=args.force)
    steps = Steps("check")  # on a terminal only: each step and its clock
    try:
        result = run_check(spec, step=steps.step)
    finally:
        steps.close()
    if args.report:
        write_report(args.report, report_text(result))
    if args.json:
        json.dump(result.to_json(), sys.stdout, indent=2, sort_keys=True)
        sys.stdout.write("\n")
    else:
        print("\n".join(summary_lines(result)))
    if not result.self_consistent:
        print("formation check: the derivation is NOT self-consistent", file=sys.stderr)
        return 1
    if args.strict and result.differing_terms:
        names = ", ".join(result.differing_terms)
        print(
            f"formation check: printed terms differ from the derivation: {names}", file=sys.stderr
        )
        return 1
    return 0

"""``formation generate``: write generated/<model>/, or check that it is up to date."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from derive.generate import build_model_artifacts, check_generated
from derive.model_file import load_model
from runtime.base.errors import FormationError
from runtime.base.paths import generate_target
from runtime.ccode.reals import REALS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model",
        metavar="NAME|PATH",
        help="model name in derive/models/ or a path to a model file (default: paper; "
        "with --check: every model)",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output folder (default: generated/<model name>/ in a source checkout; from an "
        "installed package, $FORMATION_DATA/generated/<model name>/ for a model it does not "
        "ship); replaced as a whole, only if formation wrote everything in it",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace --out even when it holds files formation did not write",
    )
    p.add_argument(
        "--real",
        choices=REALS,
        default="double",
        help="C floating-point type of the generated sources (default: double)",
    )
    p.add_argument(
        "--no-compile",
        action="store_true",
        help="skip compiling the C sources and running their self-test",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="regenerate every model (or --model) into a temporary folder and fail "
        "if generated/ differs (lists each stale file with a short diff, and folders "
        "of generated/ without a model file)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    if args.check:
        if args.out is not None or args.force:
            raise FormationError("--check compares generated/; --out and --force do not apply")
        stale = check_generated([args.model] if args.model else None)
        if args.json:
            rows = [{"model": s.model, "path": s.path, "diff": s.diff} for s in stale]
            print(json.dumps({"up_to_date": not stale, "stale": rows}, indent=2))
        elif stale:
            for s in stale:
                print(f"stale: generated/{s.model}/{s.path}")
                for line in s.diff.splitlines():
                    print(f"    {line}")
        else:
            print("generated/ is up to date")
        if stale:
            print(
                f"formation generate --check: {len(stale)} stale file(s); "
                "run `make generate` to update generated/",
                file=sys.stderr,
            )
            return 1
        return 0
    spec = load_model(args.model or "paper")
    out = args.out or generate_target(spec.name)
    start = time.perf_counter()
    result = build_model_artifacts(
        spec, out, real=args.real, compile_c=not args.no_compile, force=args.force
    )
    elapsed = time.perf_counter() - start
    if args.json:
        print(
            json.dumps(
                {
                    "model": result.model,
                    "out": str(result.out_dir),
                    "real": args.real,
                    "functions": list(result.functions),
                    "compiled": result.compiled,
                    "seconds": round(elapsed, 2),
                },
                indent=2,
            )
        )
    else:
        what = "compiled and self-tested" if result.compiled else "not compiled"
        print(
            f"generated {result.out_dir} ({len(result.functions)} functions, {args.real}, "
            f"C {what}) in {elapsed:.1f} s"
        )
    return 0

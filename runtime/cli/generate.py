"""``formation generate``: write a model's generated folder, or check generated/.

Where it writes: ``--out DIR`` when given; a shipped model (``--model paper``, or its
file ``derive/models/paper.toml``) writes its ``generated/<name>/``; any other model file
is generated into the user cache entry that ``formation simulate --model FILE`` and
``formation export-c --model FILE`` use (:mod:`runtime.model.reference`), never into the
package's ``generated/``. A model file named like a shipped model but with other
contents is refused unless ``--out`` says where it goes.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shlex
import sys
import time
from pathlib import Path

from derive.generate import build_model_artifacts, check_generated
from derive.model_file import MODELS_DIR, ModelSpec, load_model
from runtime.base.errors import FormationError
from runtime.base.paths import display_path, generate_target, generated_dir
from runtime.ccode.reals import REALS
from runtime.cli.models import resolve
from runtime.model.reference import cache_entry, entry_problem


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
        help="output folder, replaced as a whole, only if formation wrote everything in it; "
        "use it afterwards as --model DIR (default: a shipped model's generated/<name>/; "
        "any other model file goes to the user cache that --model FILE uses)",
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
    if args.out is None and not _is_shipped(spec):
        return _generate_into_cache(spec, args)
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


def _is_shipped(spec: ModelSpec) -> bool:
    """True for a shipped model's own file, or a copy of it byte for byte; a model file of
    another content named like a shipped model is refused (it would overwrite
    ``generated/<name>/``)."""
    shipped = MODELS_DIR / f"{spec.name}.toml"
    if shipped.is_file() and Path(spec.source).resolve() == shipped.resolve():
        return True
    if shipped.is_file() and shipped.read_text(encoding="utf-8") == spec.text:
        return True
    if shipped.is_file() or generated_dir(spec.name).exists():
        src = display_path(spec.source)
        raise FormationError(
            f"model file {src} is named {spec.name!r} like the shipped model "
            f"derive/models/{spec.name}.toml but differs from it, and generating it would "
            f"overwrite generated/{spec.name}/: give it a name of its own (its `name` key), "
            f"or write it elsewhere with --out DIR and use it as --model DIR; "
            f"`formation simulate SCENARIO --model {shlex.quote(src)}` also uses it as it is"
        )
    return False


def _generate_into_cache(spec: ModelSpec, args: argparse.Namespace) -> int:
    """A model file of the user's without ``--out``: its cache entry (module docstring)."""
    if args.real != "double" or args.force:
        raise FormationError(
            "a model file without --out is generated into the user cache (double, for "
            "simulate and export-c); give --out DIR for --real float or --force"
        )
    start = time.perf_counter()
    raw = Path(spec.source).read_bytes()
    fresh = entry_problem(cache_entry(raw), hashlib.sha256(raw).hexdigest()) is not None
    ref = resolve(Path(spec.source))
    elapsed = time.perf_counter() - start
    src = display_path(spec.source)
    if args.json:
        doc = {"model": ref.name, "out": str(ref.folder), "cache": True, "generated": fresh}
        print(json.dumps({**doc, "seconds": round(elapsed, 2)}, indent=2))
    elif fresh:
        print(
            f"generated {src} into the cache {ref.folder} (what --model {src} uses) "
            f"in {elapsed:.1f} s"
        )
    else:
        print(f"{src} is up to date in the cache {ref.folder} (what --model {src} uses)")
    return 0

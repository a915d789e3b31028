"""Run the benchmarks: every ``tests/benchmarks/bench_*.py`` module's ``main() -> dict``.

Usage (``make bench`` runs all of them)::

    .venv/bin/python tests/benchmarks/run.py            # every bench_*.py
    .venv/bin/python tests/benchmarks/run.py codegen    # only bench_codegen.py

Each module's ``main()`` returns a JSON-serialisable dict (nested dicts allowed).
The numbers are printed as one table per module (nested keys joined with ``.``)
and written to ``out/benchmarks.json`` under the module's name, together with
the machine and tool versions; modules not run this time keep their previous
entry in that file. Benchmarks make no assertions: ``targets`` entries carry a
``met`` flag, and the run exits 1 only if a module raises.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import json
import os
import platform
import sys
import traceback
from pathlib import Path
from types import ModuleType

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
RESULTS = REPO / "out" / "benchmarks.json"  # results/ is formation reproduce's folder

if str(REPO) not in sys.path:  # run as a script: make derive/ and runtime/ importable
    sys.path.insert(0, str(REPO))


def available() -> dict[str, Path]:
    """Benchmark name (``bench_codegen.py`` -> ``codegen``) -> module file, sorted."""
    return {p.stem.removeprefix("bench_"): p for p in sorted(HERE.glob("bench_*.py"))}


def load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"benchmarks.{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def flatten(data: object, prefix: str = "") -> list[tuple[str, object]]:
    if isinstance(data, dict):
        rows: list[tuple[str, object]] = []
        for key, value in data.items():
            rows += flatten(value, f"{prefix}.{key}" if prefix else str(key))
        return rows
    return [(prefix, data)]


def fmt(value: object) -> str:
    if isinstance(value, bool) or not isinstance(value, float):
        return str(value)
    return f"{value:.4g}"


def table(name: str, result: dict) -> str:
    rows = flatten(result)
    width = max((len(k) for k, _ in rows), default=0)
    lines = [f"== {name} ==", f"{'metric'.ljust(width)}  value", f"{'-' * width}  -----"]
    lines += [f"{key.ljust(width)}  {fmt(value)}" for key, value in rows]
    return "\n".join(lines)


def machine() -> dict:
    import casadi
    import numpy
    import sympy

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "casadi": casadi.__version__,
        "sympy": sympy.__version__,
        "numpy": numpy.__version__,
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }


def main(argv: list[str] | None = None) -> int:
    benches = available()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help=f"benchmarks to run (default: all of {', '.join(benches)})",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=RESULTS,
        help="JSON file to update (default: out/benchmarks.json)",
    )
    args = parser.parse_args(argv)
    names = [n.removeprefix("bench_").removesuffix(".py") for n in args.names] or list(benches)
    unknown = [n for n in names if n not in benches]
    if unknown:
        print(
            f"run.py: unknown benchmark(s) {', '.join(unknown)} (known: {', '.join(benches)})",
            file=sys.stderr,
        )
        return 2

    stored: dict = {}
    if args.out.is_file():
        try:
            stored = json.loads(args.out.read_text())
        except json.JSONDecodeError:
            stored = {}
    stored.setdefault("benchmarks", {})
    failed = []
    for name in names:
        print(f"running {name} ...", file=sys.stderr, flush=True)
        try:
            result = load(benches[name]).main()
        except Exception:  # report and go on with the other modules
            traceback.print_exc()
            failed.append(name)
            continue
        print(table(name, result), flush=True)
        stored["benchmarks"][name] = {
            "run_at": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "machine": machine(),
            "result": result,
        }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(stored, indent=2, sort_keys=True) + "\n")
    print(
        json.dumps(
            {n: stored["benchmarks"][n]["result"] for n in names if n not in failed}, indent=2
        )
    )
    print(f"wrote {args.out}", file=sys.stderr)
    if failed:
        print(f"run.py: {', '.join(failed)} failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``formation reproduce``: the audit, the four scenarios of §4 with every controller, a report."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.reproduce import PAPER_SCENARIOS, run_scenario
from runtime.reproduce_report import build_report


def run_audit(model: str = "paper") -> dict:
    """The audit of ``formation check --model MODEL --json``, as its JSON document."""
    from derive.check import run_check
    from derive.model_file import load_model

    return json.loads(json.dumps(run_check(load_model(model)).to_json(), sort_keys=True))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("results"), metavar="DIR",
                   help="output folder (default: results/)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="simulated time per scenario [s] (default: the scenario's, 20 s)")
    p.add_argument("--seed", type=int, metavar="N", help="seed of the Delta draws (eq. 30)")
    p.add_argument("--json", action="store_true", help="print the claims as JSON")


def run(args: argparse.Namespace) -> int:
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FormationError(f"cannot create {args.out}: {exc.strerror}") from None
    progress = not args.json
    if progress:
        print("audit: formation check --model paper", file=sys.stderr)
    audit = run_audit("paper")
    results = [
        run_scenario(name, figs, args.out, duration=args.duration, seed=args.seed,
                     progress=progress)
        for name, figs in PAPER_SCENARIOS
    ]
    files = build_report(audit, results, args.out)
    summary = {
        "audit": {"residual_zero": audit["residual_zero"],
                  "terms": {k: v["verdict"] for k, v in audit["terms"].items()}},
        "scenarios": {
            r.scenario.name: {
                "completed": all(run.completed for run in r.runs.values()),
                "claims": [c.to_json() for c in r.claims],
            }
            for r in results
        },
        "report": [str(f) for f in files],
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True))
    else:
        for r in results:
            wins = sum(bool(c.beats_l and c.beats_psi) for c in r.claims)
            print(f"{r.scenario.name:<16} R-A SMC beats SMC (l and psi) for {wins} of "
                  f"{len(r.claims)} followers")
        print(f"report: {files[0]} and {files[1]}")
    ok = audit["self_consistent"] and all(
        run.completed for r in results for run in r.runs.values()
    )
    return 0 if ok else 1

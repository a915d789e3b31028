"""``formation reproduce``: the audit, the four scenarios of §4 with every controller, a report."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from runtime.base import strict_json
from runtime.base.owned_dir import owned_dir
from runtime.base.progress import Steps
from runtime.report.reproduce import PAPER_SCENARIOS, REPORT_SECTIONS, run_scenario
from runtime.report.reproduction import LONG_HORIZON_DIR, build_report
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import check_resources, with_overrides


def run_audit(model: str = "paper", progress: bool = False) -> dict:
    """The audit of ``formation check --model MODEL --json``, as its JSON document; with
    ``progress``, each step and its clock on a terminal."""
    from derive.check import run_check
    from derive.model_file import load_model

    steps = Steps("audit") if progress else None
    try:
        result = run_check(load_model(model), step=steps.step if steps else None)
    finally:
        if steps:
            steps.close()
    return json.loads(json.dumps(result.to_json(), sort_keys=True))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results"),
        metavar="DIR",
        help="output folder (default: results/); replaced as a whole, only if "
        "formation wrote everything in it",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace --out even when it holds files formation did not write",
    )
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated time per scenario [s] (default: the scenario's, 20 s)",
    )
    p.add_argument("--seed", type=int, metavar="N", help="seed of the Delta draws (eq. 30)")
    p.add_argument("--json", action="store_true", help="print the claims as JSON")
    p.add_argument(
        "--animate",
        action="store_true",
        help="also write <scenario>/<scenario>_animation.mp4 of each R-A SMC run (the "
        "report's HTML animates every scenario either way)",
    )
    p.add_argument(
        "--no-figures",
        action="store_true",
        help="skip the PNG figures (the logs, metrics and report without their images; "
        "the report's HTML still animates every scenario)",
    )
    p.add_argument(
        "--physics",
        action="store_true",
        help="also run the section 'on a physics engine': the four scenarios on MuJoCo "
        "(R-A SMC and SMC, the default robot of docs/physics.md) beside eq. (3); their "
        "results in <out>/physics/ (default: off)",
    )
    p.add_argument(
        "--long-horizon",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="also run the section 'the long horizon': the four scenarios for an "
        "hour on the C backend, with the paper's settings and with each remedy "
        "(default: off; about a minute on a warm C cache)",
    )


def _command(args: argparse.Namespace) -> str:
    """The command recorded in the output folder's manifest."""
    parts = ["formation", "reproduce"]
    for flag, value in (("--duration", args.duration), ("--seed", args.seed)):
        if value is not None:
            parts += [flag, str(value)]
    if args.long_horizon:
        parts.append("--long-horizon")
    if args.physics:
        parts.append("--physics")
    if args.animate:
        parts.append("--animate")
    if args.no_figures:
        parts.append("--no-figures")
    return shlex.join(parts)


def run(args: argparse.Namespace) -> int:
    for name, _ in PAPER_SCENARIOS:  # the overrides are checked before the audit runs
        check_resources(
            with_overrides(load_scenario(name), duration=args.duration, seed=args.seed), 1
        )
    with owned_dir(args.out, command=_command(args), force=args.force) as staging:
        audit, results, files, summary = _reproduce(args, staging)
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True))
    else:
        for r in results:
            wins = sum(bool(c.beats_l and c.beats_psi) for c in r.claims)
            print(
                f"{r.scenario.name:<16} R-A SMC beats SMC (l and psi) for {wins} of "
                f"{len(r.claims)} followers"
            )
        print(f"report: {files[0]} and {files[1]}")
    ok = audit["self_consistent"] and all(run.completed for r in results for run in r.runs.values())
    return 0 if ok else 1


def _reproduce(args: argparse.Namespace, staging: Path) -> tuple[dict, list, list[Path], dict]:
    """Audit, scenarios and report into ``staging`` (which becomes ``args.out``)."""
    progress = not args.json
    if progress:
        print("audit: formation check --model paper", file=sys.stderr)
    audit = run_audit("paper", progress=progress)
    results = [
        run_scenario(
            name,
            figs,
            staging,
            duration=args.duration,
            seed=args.seed,
            progress=progress,
            animate=args.animate,
            figures=not args.no_figures,
        )
        for name, figs in PAPER_SCENARIOS
    ]
    extra = [
        b
        for sec in REPORT_SECTIONS
        for b in sec(
            staging,
            duration=args.duration,
            seed=args.seed,
            progress=progress,
            figures=not args.no_figures,
        )
    ]
    if args.physics:
        from runtime.report.physics import physics_section

        if progress:
            print("on a physics engine: the four scenarios on MuJoCo", file=sys.stderr)
        extra += physics_section(results, staging, progress=progress, figures=not args.no_figures)
    long_runs = None
    if args.long_horizon:
        from runtime.report.long_horizon import run_long_horizon

        if progress:
            print("the long horizon: 1 h per run on the C backend", file=sys.stderr)
        folder = staging / LONG_HORIZON_DIR
        long_runs = run_long_horizon(
            tuple(n for n, _ in PAPER_SCENARIOS), folder, progress=progress
        )
        (folder / "metrics.json").write_text(
            strict_json.dumps(long_runs, indent=2, sort_keys=True) + "\n"
        )
    steps = Steps("report") if progress else None
    if steps:
        steps.step("report.md and report.html (figures and animations embedded)")
    try:
        built = build_report(audit, results, staging, long_horizon=long_runs, sections=(extra,))
    finally:
        if steps:
            steps.close()
    files = [args.out / f.relative_to(staging) for f in built]
    summary = {
        "audit": {
            "residual_zero": audit["residual_zero"],
            "terms": {k: v["verdict"] for k, v in audit["terms"].items()},
        },
        "scenarios": {
            r.scenario.name: {
                "completed": all(run.completed for run in r.runs.values()),
                "claims": [c.to_json() for c in r.claims],
            }
            for r in results
        },
        "report": [str(f) for f in files],
    }
    if long_runs is not None:
        summary["long_horizon"] = {
            name: {
                remedy: {
                    v: {"completed": r["completed"], "stop": r["stop"]} for v, r in runs.items()
                }
                for remedy, runs in by.items()
            }
            for name, by in long_runs.items()
        }
    (staging / "summary.json").write_text(
        strict_json.dumps(summary, indent=2, sort_keys=True) + "\n"
    )
    return audit, results, files, summary

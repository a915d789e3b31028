"""``formation campaign``: a Monte Carlo robustness study on Dask (runtime/campaign/)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.campaign.execute import BATCH, REPORT, SUMMARY, run_campaign
from runtime.campaign.spec import load_campaign
from runtime.campaign.store import RUNS, journal_dir
from runtime.results.figures import CONTROLLER_LABELS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "campaign",
        metavar="CAMPAIGN|PATH",
        help="campaign name in runtime/campaigns/ or a path to a campaign file",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output folder (default: results/campaign-<name>/); a killed campaign "
        "restarted with the same file and --out runs only the missing rows",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes of the local cluster (default: one per core); "
        "every server it starts listens on 127.0.0.1",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on this existing Dask cluster (dask scheduler / dask worker) instead",
    )
    p.add_argument(
        "--backend",
        choices=("c", "python"),
        help="simulation backend of every run (default: the campaign file's, else c)",
    )
    p.add_argument(
        "--batch",
        type=int,
        default=BATCH,
        metavar="N",
        help=f"rows flushed to disk per batch; a crash loses at most one (default: {BATCH})",
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="on resume, run again the rows that ended with an error",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace --out even when it holds files formation did not write",
    )
    p.add_argument("--json", action="store_true", help="print summary.json")


def _command(args: argparse.Namespace) -> str:
    parts = ["formation", "campaign", str(args.campaign)]
    if args.backend:
        parts += ["--backend", args.backend]
    return shlex.join(parts)


def resume_command(args: argparse.Namespace) -> str:
    """The command that resumes this campaign, quoted for pasting into a shell."""
    parts = ["formation", "campaign", str(args.campaign)]
    for flag, value in (
        ("--out", args.out),
        ("--backend", args.backend),
        ("--workers", args.workers),
        ("--scheduler", args.scheduler),
    ):
        if value is not None:
            parts += [flag, str(value)]
    if args.batch != BATCH:
        parts += ["--batch", str(args.batch)]
    return shlex.join(parts)


def run(args: argparse.Namespace) -> int:
    campaign = load_campaign(args.campaign)
    if args.backend:
        import dataclasses

        campaign = dataclasses.replace(campaign, backend=args.backend)
    if args.batch < 1:
        raise FormationError(f"--batch must be >= 1, got {args.batch}")
    if args.workers is not None and args.scheduler:
        raise FormationError("--workers sizes the local cluster; --scheduler uses another one")
    out = args.out or Path("results") / f"campaign-{campaign.name}"
    try:
        summary = run_campaign(
            campaign,
            out,
            workers=args.workers,
            scheduler=args.scheduler,
            batch=args.batch,
            force=args.force,
            retry_failed=args.retry_failed,
            progress=not args.json,
            command=_command(args),
        )
    except KeyboardInterrupt:
        print(
            f"formation campaign: interrupted; the rows computed so far are kept in "
            f"{shlex.quote(str(journal_dir(out)))}; resume with: {resume_command(args)}",
            file=sys.stderr,
        )
        return 130
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True, allow_nan=False))
    else:
        rate = summary.get("runs_per_second")
        print(
            f"{summary['runs']} runs ({summary['computed']} computed here, {summary['reused']} "
            f"reused) in {summary['wall_time']:.1f} s"
            + (f", {rate:.1f} runs/s on {summary['workers']} workers" if rate else "")
        )
        for c, block in summary["overall"]["controllers"].items():
            lo, hi = block["success_ci95"] or (None, None)
            print(
                f"{CONTROLLER_LABELS.get(c, c):<14} holds the formation in "
                f"{block['successes']}/{block['runs']} runs "
                f"({100 * (block['success_rate'] or 0):.1f} %, 95 % CI "
                f"{100 * (lo or 0):.1f}-{100 * (hi or 0):.1f} %)"
            )
        for w in summary["overall"]["paired"]:
            lo, hi = w["ci95"]
            if w["win_rate"] is None:
                continue
            both = w.get("both_failed", 0)
            print(
                f"{w['a']} beats {w['b']} on {w['metric']} in {100 * w['win_rate']:.1f} % of "
                f"{w.get('compared', w['draws'])} paired draws (95 % CI "
                f"{100 * (lo or 0):.1f}-{100 * (hi or 0):.1f} %)"
                + (f"; {both} draws where both failed left out" if both else "")
            )
        print(f"results in {out}/ ({RUNS}, {SUMMARY}, {REPORT})")
    if summary["errors"]:
        print(
            f"formation campaign: {summary['errors']} runs ended with an error (column 'error' "
            f"of {out / RUNS}; --retry-failed runs them again)",
            file=sys.stderr,
        )
        return 1
    return 0

"""``formation animate``: an MP4 or GIF of a logged run (``log-<controller>.npz`` of
``formation simulate``), or of a scenario simulated on the spot.

Robots with their headings, the formation links, trails and the time, in an overview and
a close-up around the team's centre (:mod:`runtime.results.animation`); a long run is decimated to
at most ``--max-frames`` frames, so the file's size stays bounded. The file is written
beside itself and renamed into place; an existing file is replaced only with ``--force``.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.control.sliding_mode import VARIANTS
from runtime.results.animation import FORMATS, MAX_FRAMES, write_animation
from runtime.team.log import SimulationLog


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "source",
        metavar="LOG.npz|RESULTS_DIR|SCENARIO",
        help="a run's log (log-<controller>.npz), a folder of formation simulate (its "
        "--controller log), or a scenario name or file to simulate first",
    )
    p.add_argument(
        "--controller",
        default="ra-smc",
        choices=VARIANTS,
        help="which run of a results folder or scenario (default: ra-smc)",
    )
    p.add_argument("--duration", type=float, metavar="S", help="simulated time of a scenario [s]")
    p.add_argument(
        "--backend",
        choices=("python", "c"),
        default="python",
        help="backend simulating a scenario (default: python)",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="output .mp4 or .gif (default: <scenario>-<controller>.mp4 in the current folder)",
    )
    p.add_argument("--fps", type=int, default=20, metavar="N", help="frames per second (20)")
    p.add_argument(
        "--max-frames",
        type=int,
        default=MAX_FRAMES,
        metavar="N",
        help=f"most frames; a longer run is decimated (default: {MAX_FRAMES})",
    )
    p.add_argument("--force", action="store_true", help="replace an existing output file")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")


def _log(args: argparse.Namespace) -> SimulationLog:
    src = Path(args.source)
    if src.suffix == ".npz":
        if not src.is_file():
            raise FormationError(f"{src}: no such log file")
        return SimulationLog.from_npz(src)
    if src.is_dir():
        path = src / f"log-{args.controller}.npz"
        if not path.is_file():
            raise FormationError(
                f"{src}: no log-{args.controller}.npz (a formation simulate folder?)"
            )
        return SimulationLog.from_npz(path)
    from runtime.scenario.spec import load_scenario
    from runtime.sim.simulate import simulate, with_overrides

    scenario = with_overrides(load_scenario(args.source), duration=args.duration)
    run = simulate(scenario, args.controller, progress=not args.json, backend=args.backend)
    return run.log


def _check_out(out: Path, force: bool) -> None:
    if out.is_dir():
        raise FormationError(f"--out {out}: is a folder")
    if out.exists() and not force:
        raise FormationError(f"{out} exists; replace it with --force")
    if not out.parent.is_dir():
        raise FormationError(f"--out {out}: folder {out.parent} does not exist")


def run(args: argparse.Namespace) -> int:
    if args.fps < 1:
        raise FormationError(f"--fps must be >= 1, got {args.fps}")
    if args.max_frames < 2:
        raise FormationError(f"--max-frames must be >= 2, got {args.max_frames}")
    if args.out is not None and args.out.suffix not in FORMATS:
        raise FormationError(f"--out {args.out}: expected a {' or '.join(FORMATS)} file")
    log = _log(args)
    if log.n_samples < 2:
        raise FormationError(
            f"{args.source}: the log has {log.n_samples} sample(s), nothing to animate"
        )
    out = args.out or Path(f"{log.scenario}-{log.controller}.mp4")
    if out.is_dir():
        raise FormationError(f"--out {out}: is a folder")
    if out.exists() and not args.force:
        raise FormationError(f"{out} exists; replace it with --force")
    if not out.parent.is_dir():
        raise FormationError(f"--out {out}: folder {out.parent} does not exist")
    tmp = out.with_name(f".{out.stem}.new-{os.getpid()}-{secrets.token_hex(4)}{out.suffix}")
    try:
        write_animation(log, tmp, fps=args.fps, max_frames=args.max_frames)
        os.replace(tmp, out)
    except OSError as exc:
        raise FormationError(f"cannot write {out}: {exc.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)
    size = out.stat().st_size
    if args.json:
        print(json.dumps({"out": str(out), "bytes": size, "scenario": log.scenario,
                          "controller": log.controller}))  # fmt: skip
    else:
        print(f"animation {out} ({size / 1024:.0f} kB)")
    return 0

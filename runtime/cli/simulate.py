"""``formation simulate``: one scenario, one or all controllers; logs, metrics, figures."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shlex
import sys
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.base.owned_dir import owned_dir, unowned_files
from runtime.cli.models import resolve
from runtime.cli.run_notes import default_out, earlier_run, say_conditions
from runtime.control.sliding_mode import VARIANTS
from runtime.model.facts import model_facts
from runtime.model.reference import shipped_models
from runtime.pil.machines import DEFAULT as DEFAULT_TARGET
from runtime.pil.machines import MACHINES
from runtime.results.metrics import METRIC_LABELS
from runtime.results.write import write_results
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import BACKENDS, Run, simulate, with_overrides
from runtime.team.step import paper_functions


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario",
        metavar="SCENARIO|PATH",
        help="scenario name in runtime/scenarios/ or a path to a scenario file",
    )
    p.add_argument(
        "--model",
        metavar="NAME|PATH",
        help="the model to simulate, instead of the scenario's `model`: a shipped name "
        f"({', '.join(shipped_models())}), a model file (generated on first use into the "
        "user cache) "
        "or a folder written by `formation generate --out`",
    )
    p.add_argument(
        "--controller",
        default="all",
        choices=(*VARIANTS, "all"),
        help="controller variant, or all of them (default: all)",
    )
    p.add_argument("--duration", type=float, metavar="S", help="simulated time [s]")
    p.add_argument("--dt", type=float, metavar="S", help="plant integration step [s]")
    p.add_argument("--seed", type=int, metavar="N", help="seed of the Delta draws (eq. 30)")
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output folder (default: results/<scenario file's stem>/, with -<model> added "
        "when --model is not the scenario's own); replaced as a whole, only if formation "
        "wrote everything in it (a line says what was replaced)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace --out even when it holds files formation did not write",
    )
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="python",
        help="python: CasADi's virtual machine (default); c: the whole loop in C, "
        "compiled on first use into a cache; pil: each follower's controller on an "
        "emulated Cortex-M board (qemu-system-arm, --target), the plant here",
    )
    p.add_argument(
        "--target",
        choices=tuple(MACHINES),
        metavar="MACHINE",
        help="with --backend pil: the QEMU board the controllers run on "
        f"({', '.join(MACHINES)}; default {DEFAULT_TARGET}; see docs/targets.md)",
    )
    p.add_argument(
        "--real",
        choices=("float", "double"),
        help="with --backend pil: the controller's real type on the target (default float)",
    )
    p.add_argument(
        "--log-every",
        type=int,
        default=1,
        metavar="K",
        help="keep every K-th controller period in the log (default: 1, all)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--animate",
        action="store_true",
        help="also write <scenario>_animation.mp4, the formation moving (R-A SMC, else the "
        "first controller run)",
    )
    p.add_argument(
        "--bag",
        action="store_true",
        help="also write run.mcap (run-<controller>.mcap for several), a ROS 2 bag of the run, "
        "and foxglove-layout.json (docs/fmi.md; needs rosbags)",
    )
    p.add_argument(
        "--plant",
        choices=("model", "mujoco", "robotarium"),
        default=None,
        help="model: the model's own plant (the default, unless the scenario's `plant` says "
        "otherwise); mujoco: wheels, castors and contacts on MuJoCo ([plant.mujoco] "
        "options; docs/physics.md; --backend c: MuJoCo's C API in the C loop), the team's "
        "MJCF written beside the logs; robotarium: "
        "the Robotarium's simulator (rps: its Euler step, clipping and checks), the "
        "scenario's experiment as `formation export-robotarium` writes it, in a process of "
        "its own",
    )
    p.add_argument(
        "--barriers",
        action="store_true",
        help="with --plant robotarium: the Robotarium's barrier certificates on",
    )
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")


class _Interrupted(Exception):
    """Ctrl-C ended a run: the runs so far, to be written beside ``--out``."""

    def __init__(self, runs: dict[str, Run]) -> None:
        super().__init__("interrupted")
        self.runs = runs


def interrupted_dir(out: Path) -> Path:
    """Where an interrupted run's results go: ``<out>.interrupted`` beside ``--out``, which
    an interrupted run leaves as it was; ``<out>.interrupted-2``, ``-3``, ... when that
    one holds files formation did not write (``--force`` never applies to it)."""
    for n in range(1, 1000):
        candidate = out.with_name(out.name + ".interrupted" + (f"-{n}" if n > 1 else ""))
        if not os.path.lexists(candidate):
            return candidate
        if (
            candidate.is_dir()
            and not candidate.is_symlink()
            and unowned_files(candidate) == ([], [])
        ):
            return candidate
    raise FormationError(f"no free folder for the interrupted run beside {out}")


def _command(args: argparse.Namespace) -> str:
    """The command recorded in the output folder's manifest."""
    parts = [
        "formation",
        "simulate",
        str(args.scenario),
        *(("--model", str(args.model)) if args.model else ()),
        "--controller",
        args.controller,
        "--backend",
        args.backend,
        *(("--target", args.target) if args.target else ()),
        *(("--real", args.real) if args.real else ()),
    ]
    for flag, value in (("--duration", args.duration), ("--dt", args.dt), ("--seed", args.seed)):
        if value is not None:
            parts += [flag, str(value)]
    if args.log_every != 1:
        parts += ["--log-every", str(args.log_every)]
    if args.no_figures:
        parts.append("--no-figures")
    if args.animate:
        parts.append("--animate")
    if args.bag:
        parts.append("--bag")
    if args.plant is not None:
        parts += ["--plant", args.plant]
    if args.barriers:
        parts.append("--barriers")
    return shlex.join(parts)


def _num(value: float | None, spec: str) -> str:
    """A metric as printed; ``null`` in metrics.json (not finite) prints as ``n/a``."""
    return "n/a" if value is None else format(value, spec)


def run(args: argparse.Namespace) -> int:
    if args.backend != "pil" and (args.target or args.real):
        raise FormationError("--target and --real are for --backend pil only")
    if args.plant == "robotarium":
        from runtime.cli.robotarium_plant import run_robotarium_plant

        return run_robotarium_plant(args, _command(args))
    scenario = with_overrides(
        load_scenario(args.scenario), duration=args.duration, dt=args.dt, seed=args.seed
    )
    own = resolve(scenario.model)
    if args.model:
        scenario = dataclasses.replace(scenario, model=str(args.model))
    ref = resolve(scenario.model)  # a model file is generated into its cache on first use
    if scenario.has_ll:
        resolve(scenario.model_ll)
    facts = model_facts(ref, scenario.radius)
    funcs = paper_functions(scenario)  # None: l-l followers or a first-order model
    variants = VARIANTS if args.controller == "all" else (args.controller,)
    other_model = ref.folder.resolve() != own.folder.resolve()
    out = args.out or default_out(scenario, ref.name if other_model else None)
    earlier = earlier_run(out)
    stopped_by_user = False
    try:
        with owned_dir(out, command=_command(args), force=args.force) as staging:
            say_conditions(scenario, facts, quiet=args.json)  # once --out is accepted
            runs: dict[str, Run] = {}
            for v in variants:
                runs[v] = simulate(
                    scenario,
                    v,
                    funcs,
                    progress=not args.json,
                    backend=args.backend,
                    log_every=args.log_every,
                    plant=args.plant,
                    target=args.target,
                    real=args.real,
                )
                if runs[v].interrupted:  # Ctrl-C: --out stays as it was
                    raise _Interrupted(runs)
            try:
                metrics = write_results(
                    runs,
                    staging,
                    figures_too=not args.no_figures,
                    shown_as=out,
                    animate=args.animate,
                )
            except KeyboardInterrupt:  # Ctrl-C while drawing: the runs are kept, undrawn
                raise _Interrupted(runs) from None
            if args.bag:
                from runtime.bag import write_bags  # rosbags, only for --bag

                write_bags({v: r.log for v, r in runs.items()}, staging)
    except _Interrupted as exc:
        runs, stopped_by_user = exc.runs, True
        out = interrupted_dir(out)
        # the logs and metrics only: drawing the figures would hold Ctrl-C for seconds
        with owned_dir(out, command=_command(args)) as staging:  # never --force
            metrics = write_results(runs, staging, figures_too=False, shown_as=out)
    if args.json:
        print(json.dumps(metrics, indent=2, sort_keys=True))
    else:
        for row in metrics["metrics"]:
            print(
                f"{row['controller']:<11} follower {row['follower']}: "
                f"{METRIC_LABELS['rms_l']} {_num(row['rms_l'], '.3e')} m, "
                f"{METRIC_LABELS['rms_psi']} {_num(row['rms_psi'], '.3e')} rad, "
                f"{METRIC_LABELS['peak_l_all']} {_num(row['peak_l_all'], '.3f')} m"
            )
        print(f"results in {out}/")
    if earlier is not None and not any(r.interrupted for r in runs.values()):
        what = "files" if earlier == "files" else f"the results of `{earlier}`"
        print(f"formation simulate: replaced {what} in {out}/", file=sys.stderr)
    stopped = [(v, r.stop) for v, r in runs.items() if r.stop]
    for v, stop in stopped:
        print(
            f"formation simulate: {v} stopped at t = {stop.time:.3f} s: {stop.reason}; "
            f"log kept up to there in {out}/",
            file=sys.stderr,
        )
    if stopped_by_user:
        print(
            f"formation simulate: interrupted; {args.out or 'the output folder'} is left as it "
            f"was, the periods run are in {out}/ (no figures)",
            file=sys.stderr,
        )
        return 130
    return 1 if stopped else 0

"""``formation export-mjcf``: a scenario's team as the MJCF its MuJoCo runs use."""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.base.paths import display_path
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import with_overrides


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario",
        metavar="SCENARIO|PATH",
        help="scenario name in runtime/scenarios/ or a path to a scenario file",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="where to write the MJCF (default: <scenario>-mujoco.xml here); an existing "
        "file is replaced only with --force",
    )
    p.add_argument("--force", action="store_true", help="replace --out if it exists")
    p.add_argument("--seed", type=int, metavar="N", help="seed of the Delta draws (eq. 30)")
    p.add_argument(
        "--options",
        action="store_true",
        help="print the scenario's [plant.mujoco] options, defaults filled in, and write "
        "nothing (docs/physics.md says what each means)",
    )
    p.add_argument("--json", action="store_true", help="print what was written as JSON")


def run(args: argparse.Namespace) -> int:
    from runtime.scenario.plant_options import OPTION_DOCS
    from runtime.sim.plants.mjcf import mujoco_options, team_mjcf

    scenario = with_overrides(load_scenario(args.scenario), seed=args.seed)
    if args.options:
        opts = mujoco_options(scenario).to_json()
        if args.json:
            print(json.dumps({k: opts[k] for k in OPTION_DOCS}, indent=2))
        else:
            for key in OPTION_DOCS:
                print(f"{key} = {json.dumps(opts[key])}")
        return 0
    out: Path = args.out or Path(f"{scenario.name}-mujoco.xml")
    if out.exists() and not args.force:
        raise FormationError(f"{display_path(out)} exists; give --force to replace it")
    delta = scenario.draw_delta()
    text = team_mjcf(scenario, delta, mujoco_options(scenario))
    try:
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(text)
        tmp.replace(out)
    except OSError as exc:
        raise FormationError(f"cannot write {display_path(out)}: {exc.strerror}") from None
    if args.json:
        print(json.dumps({"mjcf": str(out), "delta": delta.tolist()}, indent=2))
    else:
        print(
            f"{display_path(out)}: the team of {scenario.name} (Delta of seed "
            f"{scenario.delta.seed}); open it with "
            f"{shlex.join(['python', '-m', 'mujoco.viewer', f'--mjcf={out}'])}"
        )
    return 0

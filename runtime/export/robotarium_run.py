"""The closed loop of a Robotarium experiment on the Robotarium's simulator, one process a run.

:func:`run_closed_loop` is the experiment of ``formation export-robotarium`` with our
controller in place of the exported module: the Python backend's controller step
(:func:`runtime.export.reference.fsmc_reference_step`, ``fsmc_step`` on CasADi's
virtual machine) in the same :class:`~runtime.export.robotarium_loop.FormationLoop`, against
:class:`runtime.sim.plants.robotarium.RobotariumPlant`; its record has the layout of the
experiment's ``formation_record.npz``. ``rps`` keeps its error counts in a mutable default
argument, so :func:`run_in_own_process` runs each loop in a fresh process
(``python -m runtime.export.robotarium_run``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from runtime.base.errors import FormationError
from runtime.sim.plants.robotarium import INSTALL, RobotariumPlant, rps_robotarium


class _CasadiController:
    """One follower's ``fsmc_step`` on CasADi (the Python backend's step), Theta held."""

    def __init__(self, defaults: Any, fns: Any) -> None:
        from runtime.control import fuzzy

        self.defaults, self.fns = defaults, fns
        self.theta = fuzzy.initial_theta(defaults.fuzzy)

    def step(
        self, leader: np.ndarray, follower: np.ndarray, desired: np.ndarray, ui: np.ndarray
    ) -> Any:
        from runtime.export.reference import fsmc_reference_step

        res = fsmc_reference_step(
            leader, follower, desired, self.theta, self.defaults, self.fns, ui
        )
        self.theta = res.theta
        return res


def run_closed_loop(scenario: str | Path, *, barriers: bool = False) -> tuple[Any, int, str | None]:
    """The experiment of ``scenario`` on the simulator in this process (call it once per
    process): the loop (its ``rec`` and ``summary``), the steps run, the stop reason."""
    from runtime.export.robotarium import robotarium_inputs
    from runtime.export.robotarium_loop import FormationLoop
    from runtime.fsmc.defaults import controller_defaults
    from runtime.fsmc.model import load_controller_model

    setup, funcs = robotarium_inputs(scenario)
    sc = setup.scenario
    defaults = controller_defaults(sc)
    fns = load_controller_model(sc.model, any_scheme=True)
    r = float(defaults.radius)

    def relative(q_i: np.ndarray, q_k: np.ndarray) -> tuple[float, float]:
        out = fns.relative_state(q_i, q_k, r)
        return float(out[0]), float(out[1])

    barrier = None
    if barriers:
        try:
            from rps.utilities.barrier_certificates import create_unicycle_barrier_certificate
        except ImportError:
            raise FormationError(
                f"the barrier certificates need rps and cvxopt: {INSTALL}"
            ) from None

        barrier = create_unicycle_barrier_certificate()
    loop = FormationLoop(
        [_CasadiController(defaults, fns) for _ in setup.leaders],
        setup.leaders,
        setup.desired,
        setup.leader_v,
        setup.leader_w,
        relative,
        setup.steps,
        barrier,
    )
    plant = RobotariumPlant()
    plant.reset(setup.poses)
    poses = setup.poses.copy()
    done = 0
    for n in range(setup.steps):
        U = loop.commands(n, poses)
        poses = plant.step(U)
        done = n + 1
        if plant.stop_reason() is not None:
            break
    loop.rec["final_poses"] = poses
    return loop, done, plant.stop_reason()


def run_in_own_process(
    scenario: str | Path, record: Path, *, barriers: bool = False, timeout: float = 600.0
) -> dict[str, Any]:
    """:func:`run_closed_loop` in a fresh Python process (``rps``'s error counts are
    per process), its record written to ``record`` (NPZ); returns its summary."""
    rps_robotarium()
    cmd = [
        sys.executable,
        "-m",
        "runtime.export.robotarium_run",
        str(scenario),
        "--record",
        str(record),
    ]
    if barriers:
        cmd.append("--barriers")
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise FormationError(f"the Robotarium run did not end within {timeout:g} s") from None
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines() or ["(no output)"]
        raise FormationError(lines[-1].removeprefix("formation: error: "))
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def main(argv: list[str] | None = None) -> int:
    """The child process of :func:`run_in_own_process`: one run, its record, a JSON line."""
    p = argparse.ArgumentParser(prog="python -m runtime.export.robotarium_run")
    p.add_argument("scenario")
    p.add_argument("--record", type=Path, required=True)
    p.add_argument("--barriers", action="store_true")
    args = p.parse_args(argv)
    try:
        loop, done, stop = run_closed_loop(args.scenario, barriers=args.barriers)
    except FormationError as exc:
        print(f"formation: error: {exc}", file=sys.stderr)
        return 2
    with tempfile.NamedTemporaryFile(dir=args.record.parent, suffix=".npz", delete=False) as tmp:
        pass
    loop.save(
        tmp.name,
        steps_run=done,
        stop=stop or "",
        barriers=args.barriers,
        scenario=loop_scenario_name(args.scenario),
    )
    Path(tmp.name).replace(args.record)
    half = done // 2
    rms = np.sqrt(np.nanmean(loop.rec["e_l"][half:done] ** 2, axis=0))
    print(
        json.dumps(
            {
                "steps": done,
                "stop": stop,
                "rms_e_l": [float(v) for v in rms],
                "summary": loop.summary(),
            }
        )
    )
    return 0


def loop_scenario_name(scenario: str | Path) -> str:
    from runtime.scenario.spec import load_scenario

    return load_scenario(scenario).name


if __name__ == "__main__":
    sys.exit(main())

"""The Robotarium's own simulator (``rps``) as a plant, and the closed loop on it.

:class:`RobotariumPlant` wraps ``rps.robotarium.Robotarium``: its explicit Euler step of
the unicycle (eq. 1) every 0.033 s, its clipping of ``v`` and ``w`` in
``set_velocities``, and its checks (boundary, collision, actuator: ``_validate``, run in
each ``step`` before the poses move) as stop reasons. The team's state is the ``3 x N``
poses. ``rps`` keeps its error counts in a mutable default argument (``_validate(self,
errors={})``), so a second ``Robotarium`` in one process inherits the first one's errors:
:func:`run_in_own_process` runs each closed loop in a process of its own.

:func:`run_closed_loop` is the experiment of ``formation export-robotarium`` with our
controller in place of the exported module: the Python backend's controller step
(:func:`runtime.export.scheme_reference.scheme_reference_step`, ``fsmc_step`` on CasADi's
virtual machine) in the same :class:`~runtime.export.robotarium_loop.FormationLoop`, so its
record has the layout of the experiment's ``formation_record.npz``.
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

#: The install command named when ``rps`` is missing.
INSTALL = (
    "pip install 'formation-smc[robotarium]' (robotarium_python_simulator==0.0.0, cvxopt==1.3.3)"
)
#: The simulator's error keys, in the order they are reported.
ERRORS = ("boundary", "collision", "actuator")


def _rps() -> Any:
    try:
        import rps.robotarium as robotarium
    except ImportError:
        raise FormationError(f"the Robotarium plant needs rps: {INSTALL}") from None
    return robotarium


class RobotariumPlant:
    """The Robotarium's simulator behind the plant protocol (module docstring)."""

    def __init__(self) -> None:
        self._robotarium = _rps()
        self._sim: Any = None
        self._stop: str | None = None
        self._steps = 0

    def reset(self, X0: np.ndarray) -> None:
        """A new simulator with the robots at the poses ``X0`` (``3 x N``)."""
        X0 = np.array(X0, dtype=float)
        self._sim = self._robotarium.Robotarium(
            number_of_robots=int(X0.shape[1]),
            show_figure=False,
            sim_in_real_time=False,
            initial_conditions=X0.copy(),
        )
        self._stop, self._steps = None, 0
        self._poses = np.array(self._sim.get_poses(), dtype=float)

    def step(self, U: np.ndarray) -> np.ndarray:
        """Send ``U`` (``2 x N``), step the simulator once, return its poses (a copy)."""
        sim = self._sim
        sim.set_velocities(np.arange(U.shape[1]), np.array(U, dtype=float))
        sim.step()
        self._steps += 1
        errors = getattr(sim, "_errors", {})
        hit = [k for k in ERRORS if errors.get(k)]
        if hit and self._stop is None:
            self._stop = f"the Robotarium simulator reports a {hit[0]} error at step {self._steps}"
        self._poses = np.array(sim.get_poses(), dtype=float)
        return self._poses.copy()

    def stop_reason(self) -> str | None:
        return self._stop


class _CasadiController:
    """One follower's ``fsmc_step`` on CasADi (the Python backend's step), Theta held."""

    def __init__(self, defaults: Any, fns: Any) -> None:
        from runtime import fuzzy

        self.defaults, self.fns = defaults, fns
        self.theta = fuzzy.initial_theta(defaults.fuzzy)

    def step(
        self, leader: np.ndarray, follower: np.ndarray, desired: np.ndarray, ui: np.ndarray
    ) -> Any:
        from runtime.export.scheme_reference import scheme_reference_step

        res = scheme_reference_step(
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
    from runtime.fsmc.scheme_model import load_scheme_controller_model

    setup, funcs = robotarium_inputs(scenario)
    sc = setup.scenario
    defaults = controller_defaults(sc)
    fns = load_scheme_controller_model(sc.model)
    r = float(defaults.radius)

    def relative(q_i: np.ndarray, q_k: np.ndarray) -> tuple[float, float]:
        out = fns.relative_state(q_i, q_k, r)
        return float(out[0]), float(out[1])

    barrier = None
    if barriers:
        from rps.utilities.barrier_certificates import create_unicycle_barrier_certificate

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
    _rps()
    cmd = [
        sys.executable,
        "-m",
        "runtime.sim.plants.robotarium",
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
    p = argparse.ArgumentParser(prog="python -m runtime.sim.plants.robotarium")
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
    from runtime.scenario import load_scenario

    return load_scenario(scenario).name


if __name__ == "__main__":
    sys.exit(main())

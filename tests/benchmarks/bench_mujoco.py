"""The MuJoCo plant's speed (docs/benchmarks.md, docs/physics.md).

1. ``closed_loop``: 20 s of line-circle's team on MuJoCo (the default robot, eq. 30's
   Delta and eq. 31's pi as forces), started at rest in its formation (the
   cross-check's poses, tests/physics/test_mujoco_plant.py) so that the run completes,
   ra-smc, the Python backend: the run's wall time and its split (MuJoCo's steps and the
   plant's Python around them; the controller's CasADi step; the rest).
2. ``constant_controls``: the same MJCF stepped for the same 20 s with the motors' torques
   held constant, one ``mj_step`` call per controller period from Python (the loop a
   user writes) and one ``mj_step(nstep)`` call for the whole run (MuJoCo alone).
3. ``model_c``: the 20 s line-circle of eq. (3) on the C backend (its library compiled
   beforehand), the run's own time.

Targets of the issue: the whole run at most 1.3 x the constant-control stepping, and at
most 10 x the eq. (3) C run.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from runtime.scenario.spec import load_scenario, parse_scenario, scenario_path  # noqa: E402
from runtime.sim.plants.mujoco import mujoco_team  # noqa: E402
from runtime.sim.simulate import initial_state, simulate  # noqa: E402

DURATION = 20.0
POSES = (
    ("[0.5, 0.0, { pi = 0.5 }]", "[-0.4198, -0.2716, -0.9966]"),
    ("[0.8, -0.4, 0.0]", "[-0.3319, -0.1557, -1.1322]"),
    ("[1.0, 0.5, { pi = 1.0 }]", "[-0.2193, -0.0836, -1.2065]"),
)


def steady_line_circle() -> str:
    text = scenario_path("line-circle").read_text()
    for old, new in POSES:
        text = text.replace(f"pose = {old}", f"pose = {new}")
    return text


def main() -> dict:
    scenario = parse_scenario(steady_line_circle(), str(scenario_path("line-circle")))
    start = time.perf_counter()
    run = simulate(scenario, "ra-smc", progress=False, plant="mujoco")
    whole = time.perf_counter() - start
    cost = run.cost or {}
    e = run.log.l[run.log.n_samples // 2 :] - scenario.desired()[:, 0]

    plant = mujoco_team(scenario, run.delta)
    n = int(round(DURATION / scenario.controller_period))
    plant.reset(initial_state(scenario))
    m, d, mj = plant.model, plant.data, plant.mj
    d.ctrl[:] = 0.01
    t0 = time.perf_counter()
    for _ in range(n):
        mj.mj_step(m, d, plant.substeps)
    python_loop = time.perf_counter() - t0
    plant.reset(initial_state(scenario))
    d.ctrl[:] = 0.01
    t0 = time.perf_counter()
    mj.mj_step(m, d, n * plant.substeps)
    one_call = time.perf_counter() - t0

    lc = load_scenario("line-circle")
    simulate(lc, "ra-smc", progress=False, backend="c")  # the library, built or loaded
    c_run = simulate(lc, "ra-smc", progress=False, backend="c")
    return {
        "closed_loop": {
            "wall_s": whole,
            "loop_s": cost.get("total_s"),
            "plant_s": cost.get("plant_s"),
            "controller_s": cost.get("controller_s"),
            "overhead_s": cost.get("overhead_s"),
            "completed": run.completed,
            "rms_l_second_half": np.sqrt(np.mean(e**2, axis=0)).tolist(),
        },
        "constant_controls": {"python_loop_s": python_loop, "one_call_s": one_call},
        "model_c": {"run_s": c_run.seconds},
        "targets": {
            "whole_vs_constant_controls": {
                "ratio": whole / python_loop,
                "target": 1.3,
                "met": whole <= 1.3 * python_loop,
            },
            "whole_vs_model_c": {
                "ratio": whole / c_run.seconds,
                "target": 10.0,
                "met": whole <= 10.0 * c_run.seconds,
            },
        },
    }


if __name__ == "__main__":
    import json

    print(json.dumps(main(), indent=2))

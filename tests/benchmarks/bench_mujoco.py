"""The MuJoCo plant's speed (docs/benchmarks.md, docs/physics.md).

1. ``closed_loop``: 20 s of line-circle's team on MuJoCo (the default robot, eq. 30's
   Delta and eq. 31's pi as forces), started at rest in its formation (the
   cross-check's poses, tests/physics/test_mujoco_plant.py) so that the run completes,
   ra-smc, the C loop over MuJoCo's C API (``--backend c``, its library built
   beforehand): the run's wall time (``simulate`` called to returned) and its split:
   ``physics_s`` MuJoCo's ``mj_step`` calls, ``plant_s`` those and the plant's C around
   them (torques, pi, measurement, stops), the rest the controllers' C, the logs and the
   Python between chunks.
2. ``closed_loop_python``: the same run in the Python loop (the reference the C loop
   equals bit for bit, tests/physics/test_mujoco_c.py), its wall time and split.
3. ``constant_controls``: the same MJCF stepped for the same 20 s with the motors' torques
   held constant, one ``mj_step`` call per controller period from Python (the loop a
   user writes) and one ``mj_step(nstep)`` call for the whole run (MuJoCo alone).
4. ``model_c``: the 20 s line-circle of eq. (3) on the C backend (its library compiled
   beforehand), the run's own time.
5. ``campaign``: draws of a campaign's worker (``runtime.campaign.worker.run_draw``, each
   its own Delta of eq. 30) of that 20 s run on MuJoCo in C, one after another in this
   process: runs per second of wall time on one core, and per second of the process's
   CPU time (what the load of other processes does not inflate).

Every timing but the Python loop's is the least of :data:`REPEATS` (the campaign's rate
the best of as many rounds): the load of a shared machine only adds time. Beside the wall
times, the process's CPU times (``cpu_s``, ``cpu_ratio``): what a loaded machine inflates
least (a run is one thread). The targets' ``met`` are on the wall times.

Targets of the issue: the whole run at most 1.3 x the constant-control stepping, at most
10 x the eq. (3) C run, and campaigns at 1 run/s/core or more on 20 s runs.
"""

from __future__ import annotations

import math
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


DRAWS = 5
#: Each timing is the least of this many repeats (a shared machine's load only adds time).
REPEATS = 3


def _closed_loop(scenario: object, backend: str) -> tuple[float, dict]:
    start, cpu = time.perf_counter(), time.process_time()
    run = simulate(scenario, "ra-smc", progress=False, plant="mujoco", backend=backend)
    whole, cpu = time.perf_counter() - start, time.process_time() - cpu
    e = run.log.l[run.log.n_samples // 2 :] - scenario.desired()[:, 0]  # type: ignore[attr-defined]
    return whole, {
        "wall_s": whole,
        "cpu_s": cpu,
        **(run.cost or {}),
        "completed": run.completed,
        "rms_l_second_half": np.sqrt(np.mean(e**2, axis=0)).tolist(),
    }


def _campaign(text: str) -> dict:
    from runtime.campaign.worker import Task, run_draw

    start, cpu = time.perf_counter(), time.process_time()
    rows = []
    for k in range(DRAWS):
        task = Task(0, k, 1000 + k, text, f"g0-d{k}.toml", "c", (("ra-smc", f"k{k}"),), "mujoco")
        rows += run_draw(task)
    seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    return {
        "runs": len(rows),
        "completed": sum(bool(r["completed"]) for r in rows),
        "seconds": seconds,
        "runs_per_s_per_core": len(rows) / seconds,
        "cpu_seconds": cpu_seconds,
        "runs_per_cpu_s": len(rows) / cpu_seconds,
    }


def main() -> dict:
    """The figures above, as one dict (printed as JSON)."""
    scenario = parse_scenario(steady_line_circle(), str(scenario_path("line-circle")))
    run = simulate(scenario, "ra-smc", progress=False, plant="mujoco", backend="c")  # the library
    whole, closed = min((_closed_loop(scenario, "c") for _ in range(REPEATS)), key=lambda r: r[0])
    python_whole, closed_python = _closed_loop(scenario, "python")

    plant = mujoco_team(scenario, run.delta)
    n = int(round(DURATION / scenario.controller_period))
    m, d, mj = plant.model, plant.data, plant.mj
    python_loop = one_call = python_loop_cpu = math.inf
    for _ in range(REPEATS):
        plant.reset(initial_state(scenario))
        d.ctrl[:] = 0.01
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(n):
            mj.mj_step(m, d, plant.substeps)
        python_loop = min(python_loop, time.perf_counter() - t0)
        python_loop_cpu = min(python_loop_cpu, time.process_time() - c0)
        plant.reset(initial_state(scenario))
        d.ctrl[:] = 0.01
        t0 = time.perf_counter()
        mj.mj_step(m, d, n * plant.substeps)
        one_call = min(one_call, time.perf_counter() - t0)

    lc = load_scenario("line-circle")
    simulate(lc, "ra-smc", progress=False, backend="c")  # the library, built or loaded
    model_c = model_c_cpu = math.inf
    for _ in range(REPEATS):
        c0 = time.process_time()
        model_c = min(model_c, simulate(lc, "ra-smc", progress=False, backend="c").seconds)
        model_c_cpu = min(model_c_cpu, time.process_time() - c0)
    campaign = max(
        (_campaign(steady_line_circle()) for _ in range(REPEATS)),
        key=lambda c: c["runs_per_s_per_core"],
    )
    return {
        "closed_loop": closed,
        "closed_loop_python": closed_python,
        "constant_controls": {
            "python_loop_s": python_loop,
            "one_call_s": one_call,
            "python_loop_cpu_s": python_loop_cpu,
        },
        "model_c": {"run_s": model_c, "cpu_s": model_c_cpu},
        "campaign": campaign,
        "targets": {
            "whole_vs_constant_controls": {
                "ratio": whole / python_loop,
                "ratio_to_one_call": whole / one_call,
                "cpu_ratio": closed["cpu_s"] / python_loop_cpu,
                "target": 1.3,
                "met": whole <= 1.3 * python_loop,
            },
            "whole_vs_model_c": {
                "ratio": whole / model_c,
                "cpu_ratio": closed["cpu_s"] / model_c_cpu,
                "target": 10.0,
                "met": whole <= 10.0 * model_c,
            },
            "campaign_runs_per_s_per_core": {
                "rate": campaign["runs_per_s_per_core"],
                "target": 1.0,
                "met": campaign["runs_per_s_per_core"] >= 1.0,
            },
            "whole_vs_its_own_physics": whole / closed["physics_s"],
            "python_loop_vs_c_loop": python_whole / whole,
        },
    }


if __name__ == "__main__":
    import json

    print(json.dumps(main(), indent=2))

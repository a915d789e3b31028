"""Processor-in-the-loop on QEMU's mps2-an386 (Cortex-M4): wall time, equivalence, cost.

1. ``formation simulate line-circle --backend pil --controller ra-smc`` over the
   full 20 s (in process, ``simulate(..., backend="pil")``): wall time and
   round trips per second (one frame each way per follower and period).
2. Equivalence over the same 20 s: the PIL run (float, arm-none-eabi-gcc 12 and
   newlib on the M4) against the host twin (the same firmware server and
   controller built with the host's gcc and glibc, float, the same host loop and
   plant) and against the double Python backend: the largest differences of
   l, psi and u, and per backend the second-half RMS of the tracking errors
   ``l - l^d``, ``wrap(psi - psi^d)`` and of ``u``, side by side; the first period
   at which PIL and host twin differ in each of l, psi, s, d_hat, u.
3. Cost on the target: instructions per ``fsmc_step`` (ra-smc, smc, ra-smc-sat)
   under ``-icount`` (bench mean of 1000 steps after 100 closed-loop periods, and
   the closed-loop mean), the calibration loop's slope (2 expected), the time per
   step at 168 and 80 MHz at one cycle per instruction and its share of the 1 ms
   period, the stack high-water mark of ``fsmc_step``; target: <= 10 000
   instructions per ra-smc step.
"""

from __future__ import annotations

import time

import numpy as np

from runtime.base.angles import wrap_angle
from runtime.control.sliding_mode import VARIANTS
from runtime.model.functions import load_model_functions
from runtime.pil import cost
from runtime.pil.backend import Link, firmware_for, run
from runtime.scenario.spec import load_scenario
from runtime.sim.plan import make_plan
from runtime.sim.recording import Recording
from runtime.sim.simulate import simulate
from runtime.team.layout import team_layout

GOAL_INSNS = 10_000
KEYS = ("l", "psi", "s", "d_hat", "u")


def _host_twin(sc, funcs) -> dict[str, np.ndarray]:
    plan = make_plan(sc, "ra-smc", funcs=funcs, backend="pil")
    lay = plan.layout
    n = plan.n_periods
    rec = Recording(n, (lay.n_robots, lay.n_followers), 1, None)
    ending = run(plan, rec, link=Link(firmware_for(sc, funcs), "host"))
    done, problem, stop, store = ending.done, ending.problem, ending.stop, rec.store
    if done != n or problem or stop:
        raise RuntimeError(f"the host twin's run stopped: {problem or stop}")
    return {k: store[k].T for k in KEYS}


def _second_half_rms(sc, logs: dict[str, np.ndarray]) -> dict[str, list[float]]:
    half = logs["l"].shape[0] // 2
    d = np.asarray(sc.desired(), dtype=float)
    e_l = logs["l"][half:] - d[:, 0]
    e_psi = wrap_angle(logs["psi"][half:] - d[:, 1])
    u = logs["u"][half:]
    rms = lambda a: np.sqrt(np.mean(a * a, axis=0))  # noqa: E731
    return {
        "e_l": [round(float(v), 6) for v in rms(e_l)],
        "e_psi": [round(float(v), 6) for v in rms(e_psi)],
        "u": [round(float(v), 3) for v in rms(u)],
    }


def _max_diff(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    return {k: float(f"{np.max(np.abs(a[k] - b[k])):.3g}") for k in ("l", "psi", "u")}


def _first_difference(a: np.ndarray, b: np.ndarray) -> int:
    """The first period whose values differ in any bit (-1: none)."""
    differ = np.any(a != b, axis=1)
    return int(np.argmax(differ)) if differ.any() else -1


def main() -> dict:
    sc = load_scenario("line-circle")
    funcs = load_model_functions(sc.model)
    firmware_for(sc, funcs)  # built (or found) before the timed run
    start = time.perf_counter()
    pil_run = simulate(sc, "ra-smc", funcs, backend="pil", progress=False)
    wall = time.perf_counter() - start
    lay = team_layout(sc)
    n = len(pil_run.log.t)
    logs = {"pil": {k: np.asarray(getattr(pil_run.log, k)).reshape(n, -1) for k in KEYS}}
    start = time.perf_counter()
    logs["host_twin"] = _host_twin(sc, funcs)
    twin_wall = time.perf_counter() - start
    py = simulate(sc, "ra-smc", funcs, backend="python", progress=False)
    logs["python"] = {k: np.asarray(getattr(py.log, k)).reshape(n, -1) for k in KEYS}
    out: dict = {
        "run": {
            "command": "formation simulate line-circle --backend pil --controller ra-smc",
            "completed": pil_run.completed,
            "periods": n,
            "wall_s": round(wall, 1),
            "round_trips_per_s": round(n * lay.n_followers / wall, 1),
            "host_twin_wall_s": round(twin_wall, 1),
        },
        "max_diff": {
            "pil_vs_host_twin": _max_diff(logs["pil"], logs["host_twin"]),
            "pil_vs_python": _max_diff(logs["pil"], logs["python"]),
            "host_twin_vs_python": _max_diff(logs["host_twin"], logs["python"]),
        },
        "second_half_rms": {k: _second_half_rms(sc, v) for k, v in logs.items()},
        "first_difference_period_pil_vs_host_twin": {
            k: _first_difference(logs["pil"][k], logs["host_twin"][k]) for k in KEYS
        },
        "cost": {},
    }
    for variant in VARIANTS:
        c, cal = cost.step_cost(sc, funcs, variant)
        out["cost"][variant] = c.to_json()
        out["cost"]["calibration_slope"] = round(cal.slope, 5)
    ra = out["cost"]["ra-smc"]["bench_mean"]
    out["targets"] = {
        "ra_smc_insns": {"value": ra, "goal": GOAL_INSNS, "met": ra <= GOAL_INSNS},
    }
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(main(), indent=1))

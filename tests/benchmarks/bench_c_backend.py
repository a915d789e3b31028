"""The C simulation backend (``formation simulate --backend c``) against the Python backend.

1. ``formation simulate line-circle --controller all --no-figures`` with
   ``--backend c`` and ``--backend python`` in the same run (subprocesses, best
   of 3; the C library is compiled once beforehand, so the timed runs load it
   from the cache), wall time and the runs' own time (``metrics.json``: building
   the Functions and the loop). Targets of the issue: under 0.5 s, and at least
   50x faster than the Python backend.
2. Cost vs followers with the C backend: a straight-line leader and 10, 100,
   1000 followers on a ray behind it, ra-smc, 20 s at 1 kHz, every 100th
   period logged (memory); the compile time of each team's library (a fresh cache)
   reported apart: a 0.01 s run that compiles minus the same run from the cache;
   then 100, 500, 1000, 2000 followers for 5 s (cost per follower and period).
3. Equality: the largest difference between the two backends' logs over the whole
   20 s of every paper scenario and controller.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from runtime.control.sliding_mode import VARIANTS
from runtime.model.functions import load_model_functions
from runtime.scenario.spec import load_scenario
from runtime.sim import csim
from runtime.sim.simulate import simulate

REPEAT = 3
FOLLOWERS = (10, 100, 1000)
SWEEP = (100, 500, 1000, 2000)
SWEEP_DURATION = 5.0
DURATION = 20.0


def _bench_runtime():
    path = Path(__file__).with_name("bench_runtime.py")
    spec = importlib.util.spec_from_file_location("bench_runtime_for_c", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _formation() -> list[str]:
    exe = Path(sys.executable).with_name("formation")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "runtime.cli"]


def bench_cli() -> dict:
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for backend in ("c", "python"):
            cmd = [*_formation(), "simulate", "line-circle", "--controller", "all",
                   "--no-figures", "--backend", backend, "--out", tmp]  # fmt: skip
            if backend == "c":  # compile into the cache first, timed apart
                start = time.perf_counter()
                subprocess.run(cmd, check=True, capture_output=True)
                out["c_first_run_wall_s"] = round(time.perf_counter() - start, 3)
            walls, loops = [], []
            for _ in range(REPEAT):
                start = time.perf_counter()
                subprocess.run(cmd, check=True, capture_output=True)
                walls.append(time.perf_counter() - start)
                runs = json.loads((Path(tmp) / "metrics.json").read_text())["runs"]
                loops.append(sum(runs[v]["seconds"] for v in VARIANTS))
            out[backend] = {"wall_s": round(min(walls), 3), "loops_s": round(min(loops), 3)}
    out["speedup_loops"] = round(out["python"]["loops_s"] / out["c"]["loops_s"], 1)
    out["speedup_wall"] = round(out["python"]["wall_s"] / out["c"]["wall_s"], 1)
    out["command"] = "formation simulate line-circle --controller all --no-figures --backend c"
    out["targets"] = {
        "c_loops_under_0.5_s": {"value": out["c"]["loops_s"], "met": out["c"]["loops_s"] < 0.5},
        "c_wall_under_0.5_s": {"value": out["c"]["wall_s"], "met": out["c"]["wall_s"] < 0.5},
        "speedup_loops_at_least_50x": {
            "value": out["speedup_loops"],
            "met": out["speedup_loops"] >= 50.0,
        },
    }
    return out


def bench_followers() -> dict:
    line = _bench_runtime().line_scenario_toml
    funcs = load_model_functions("paper")
    rows, sweep = {}, {}
    saved = os.environ.get("FORMATION_CACHE")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FORMATION_CACHE"] = str(Path(tmp) / "cache")  # really compile
        csim._loaded.clear()
        try:
            for n in FOLLOWERS:
                path = Path(tmp) / f"line-{n}.toml"
                path.write_text(line(n, duration=DURATION))
                sc = load_scenario(path)
                short = dataclasses.replace(sc, duration=0.01)
                first = simulate(short, "ra-smc", funcs, progress=False, backend="c").seconds
                again = simulate(short, "ra-smc", funcs, progress=False, backend="c").seconds
                run = simulate(sc, "ra-smc", funcs, progress=False, backend="c", log_every=100)
                rows[n] = _row(first - again, run, n)
            for n in SWEEP:  # past the caches: shorter runs, more team sizes
                path = Path(tmp) / f"sweep-{n}.toml"
                path.write_text(line(n, duration=SWEEP_DURATION))
                sc = load_scenario(path)
                short = dataclasses.replace(sc, duration=0.01)
                simulate(short, "ra-smc", funcs, progress=False, backend="c")  # compile
                run = simulate(sc, "ra-smc", funcs, progress=False, backend="c", log_every=100)
                sweep[str(n)] = round(run.seconds / n / (SWEEP_DURATION * 1000) * 1e6, 3)
        finally:
            if saved is None:
                os.environ.pop("FORMATION_CACHE", None)
            else:
                os.environ["FORMATION_CACHE"] = saved
    ratios = {
        f"{b}/{a}": round(rows[b]["run_s"] / rows[a]["run_s"], 2)
        for a, b in zip(FOLLOWERS, FOLLOWERS[1:], strict=False)
    }
    return {
        "simulated": f"{DURATION} s at 1 kHz, ra-smc, C backend, log every 100th period",
        "followers": rows,
        "ratios": ratios,
        "sweep_us_per_follower_period": {"simulated": f"{SWEEP_DURATION} s", **sweep},
    }


def _row(compile_s: float, run, n: int) -> dict:
    return {
        "compile_s": round(compile_s, 2),
        "run_s": round(run.seconds, 2),
        "per_follower_period_us": round(run.seconds / n / (DURATION * 1000) * 1e6, 3),
        "completed": run.completed,
    }


SCENARIOS = ("line-circle", "triangle-circle", "line-sine", "pentagon-line")
LOG_KEYS = ("q", "dq", "l", "psi", "s", "u", "d", "d_hat", "u_leader")


def bench_equality() -> dict:
    """Max |python - c| over every logged array, whole 20 s, every scenario and controller
    (not a timing: the record of the claim that the backends agree bit for bit)."""
    funcs = load_model_functions("paper")
    rows = {}
    for name in SCENARIOS:
        sc = load_scenario(name)
        for v in VARIANTS:
            py = simulate(sc, v, funcs, progress=False)
            c = simulate(sc, v, funcs, progress=False, backend="c")
            diff = max(float(abs(getattr(py.log, k) - getattr(c.log, k)).max()) for k in LOG_KEYS)
            rows[f"{name}.{v}"] = {"max_abs_difference": diff, "periods": c.log.n_samples}
    return rows


def main() -> dict:
    return {"cli": bench_cli(), "followers": bench_followers(), "equality": bench_equality()}


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))

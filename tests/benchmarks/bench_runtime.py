"""Runtime benchmark: ``formation simulate`` against a NumPy per-period loop, and cost vs team size.

1. ``formation simulate line-circle --controller all --no-figures --out <tmp>`` as a
   subprocess (20 s at 1 kHz, three robots, every controller: wall time including
   interpreter start, imports, building the CasADi functions, NPZ and metrics.json),
   against ``tests.oracles.loop.simulate_numpy`` for the same runs in this process
   (loop time only), with the generated functions called the ordinary way
   (``plain``) and through CasADi's zero-copy buffers (``buffer``). The runtime's
   own loop times (from metrics.json) are reported too, and the logs of the two
   implementations over the whole 20 s are compared (per controller,
   ``max |a - b| / (1 + max |b|)`` over the log arrays).
2. Cost vs followers: a straight-line leader (v = 0.5 m/s, w = 0) with 10, 100 and
   1000 followers, all following robot 1 on a ray behind it
   (``l^d = 0.3 + 0.2 (k - 1)`` m, ``psi^d = 3 pi / 4``, starting in formation), the
   paper's disturbances, ra-smc, 1 s simulated at 1 kHz: the build time (function
   construction inside ``simulate``) and the loop time, and their ratios.

``main() -> dict`` (called by tests/benchmarks/run.py); run directly to print JSON.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:  # run as a script: tests.oracles importable
    sys.path.insert(0, str(REPO))

from runtime.control.sliding_mode import VARIANTS  # noqa: E402
from runtime.model.functions import load_model_functions  # noqa: E402
from runtime.scenario.spec import load_scenario  # noqa: E402
from runtime.sim.simulate import simulate  # noqa: E402
from tests.oracles import loop as nl  # noqa: E402

FOLLOWERS = (10, 100, 1000)
REPEAT = 3  # subprocess timings: the best of REPEAT (the NumPy baseline runs once)
SCALING_DURATION = 1.0


def _formation() -> list[str]:
    exe = Path(sys.executable).with_name("formation")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "runtime.cli"]


def machine() -> dict:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "casadi": ca.__version__,
        "platform": platform.platform(),
    }


def bench_cli_vs_numpy() -> dict:
    """Part 1 of the module docstring."""
    walls, loops = [], []
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [*_formation(), "simulate", "line-circle", "--controller", "all",
               "--no-figures", "--out", tmp]  # fmt: skip
        for _ in range(REPEAT):
            start = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, text=True)
            walls.append(time.perf_counter() - start)
            runs = json.loads((Path(tmp) / "metrics.json").read_text())["runs"]
            loops.append({v: runs[v]["seconds"] for v in VARIANTS})
        best = int(np.argmin(walls))
        wall, loop = walls[best], loops[best]
        starts = []
        for _ in range(REPEAT):
            start = time.perf_counter()
            subprocess.run([*_formation(), "simulate", "--help"], check=True, capture_output=True)
            starts.append(time.perf_counter() - start)
        startup = min(starts)

    sc = load_scenario("line-circle")
    funcs = load_model_functions(sc.model)
    baseline: dict[str, dict[str, float]] = {}
    diff: dict[str, float] = {}
    for calls in nl.CALLS:
        baseline[calls] = {}
        for v in VARIANTS:
            ref = nl.simulate_numpy(sc, v, funcs, calls=calls)
            baseline[calls][v] = ref.seconds
            if calls == "buffer":
                run = simulate(sc, v, funcs, progress=False)
                diff[v] = float(f"{max(nl.max_difference(run.log, ref.log).values()):.2e}")
    total = {calls: sum(t.values()) for calls, t in baseline.items()}
    loop_total = sum(loop.values())
    return {
        "command": " ".join(["formation", *cmd[len(_formation()) :]]),
        "simulated": f"{sc.duration:g} s at 1 kHz, {1 + len(sc.followers)} robots, "
        f"{len(VARIANTS)} controllers ({len(VARIANTS) * sc.n_steps} periods)",
        "runtime_wall_s": round(wall, 3),
        "runtime_wall_all_s": [round(w, 3) for w in walls],
        "runtime_loop_s": {v: round(t, 3) for v, t in loop.items()},
        "cli_startup_s": round(startup, 3),
        "numpy_loop_s": {c: {v: round(t, 3) for v, t in d.items()} for c, d in baseline.items()},
        "numpy_total_s": {c: round(t, 3) for c, t in total.items()},
        "speedup_wall": {c: round(t / wall, 1) for c, t in total.items()},
        "speedup_loop": {c: round(t / loop_total, 1) for c, t in total.items()},
        "max_log_difference_20s": diff,
    }


def line_scenario_toml(n: int, duration: float = SCALING_DURATION, psi_d: float = 0.75) -> str:
    """``n`` followers of robot 1 on a ray behind it (part 2 of the module docstring)."""
    lines = [
        f'name = "line-{n}"', f"duration = {duration!r}",
        "[leader]", "pose = [0.0, 0.0, 0.0]", "v = 0.5", "w = 0.0",
    ]  # fmt: skip
    zeta = (psi_d - 1.0) * math.pi  # eq. (5) with theta_i = 0
    for k in range(1, n + 1):
        l_d = 0.3 + 0.2 * (k - 1)
        cx, cy = -l_d * math.cos(zeta), -l_d * math.sin(zeta)  # the castor, heading 0
        lines += ["[[followers]]", f"id = {k + 1}", f"pose = [{cx - 0.05!r}, {cy!r}, 0.0]",
                  f"desired = [{l_d!r}, {{pi = {psi_d!r}}}]"]  # fmt: skip
    return "\n".join(lines) + "\n"


def bench_followers(counts: tuple[int, ...] = FOLLOWERS) -> dict:
    """Part 2 of the module docstring."""
    funcs = load_model_functions("paper")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            path = Path(tmp) / f"line-{n}.toml"
            path.write_text(line_scenario_toml(n))
            sc = load_scenario(path)
            start = time.perf_counter()
            run = simulate(sc, "ra-smc", funcs, progress=False)
            wall = time.perf_counter() - start
            rows[n] = {
                "build_s": round(wall - run.seconds, 3),
                "run_s": round(run.seconds, 3),
                "per_follower_period_us": round(run.seconds / n / run.log.n_samples * 1e6, 2),
                "completed": run.completed,
            }
    ratios = {
        f"{b}/{a}": {"run": round(rows[b]["run_s"] / rows[a]["run_s"], 2),
                     "build": round(rows[b]["build_s"] / rows[a]["build_s"], 2)}
        for a, b in zip(counts, counts[1:], strict=False)
    }  # fmt: skip
    return {
        "scenario": "straight-line leader, followers on a ray behind it, ra-smc",
        "simulated": f"{SCALING_DURATION} s at 1 kHz",
        "followers": rows,
        "ratios": ratios,
    }


def main() -> dict:
    """Both benchmarks, with the machine they ran on."""
    return {
        "machine": machine(),
        "cli_vs_numpy": bench_cli_vs_numpy(),
        "followers": bench_followers(),
    }


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))

"""The Python backend's speed figures (docs/benchmarks.md, "The Python backend's speed").

For line-circle (20 s at 1 kHz, three robots, 20 000 periods):

1. ``formation simulate line-circle --controller ra-smc --backend B --no-figures`` as a
   subprocess, wall time, for B = python and c (the best of :data:`REPEAT`; the C backend
   warmed up once, so its library is cached);
2. ``--controller all`` on the Python backend: wall time, and per controller;
3. the time inside CasADi's VM of the Python run: ``python -m cProfile -m runtime.cli
   simulate line-circle --controller ra-smc --backend python --no-figures``, the total
   time of ``casadi._casadi.Function_call`` and ``casadi._casadi._function_buffer_eval``
   (the backend evaluates its chunks through CasADi's buffers), the best of
   :data:`REPEAT`;
4. the plain NumPy loop of the same closed loop (``tests.oracles.loop.simulate_numpy``,
   ra-smc, the generated functions called the ordinary way, ``plain``, and through
   CasADi's buffers, ``buffer``) against the Python backend's loop (``Run.seconds`` of an
   in-process ``simulate``) and against the wall time of item 1;
5. the size of the team step with every option off (``runtime.sim.plan.RunPlan.step``
   with the channels the backend computes, expanded: ``Function.n_instructions()``), and
   that of the full step (every log channel).

``main() -> dict`` (called by tests/benchmarks/run.py); run directly to print JSON.
"""

from __future__ import annotations

import dataclasses
import json
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from runtime.control.sliding_mode import VARIANTS

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:  # run as a script
    sys.path.insert(0, str(REPO))

from runtime.model.functions import ModelFunctions, load_model_functions  # noqa: E402
from runtime.scenario.spec import Scenario, load_scenario  # noqa: E402
from runtime.sim.plan import make_plan  # noqa: E402
from runtime.sim.simulate import simulate  # noqa: E402
from tests.oracles import loop as nl  # noqa: E402

REPEAT = 3
#: The CasADi entry points whose time is the VM's.
VM_CALLS = ("Function_call", "_function_buffer_eval")


def _formation() -> list[str]:
    exe = Path(sys.executable).with_name("formation")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "runtime.cli"]


def _simulate_args(backend: str, controller: str, out: str) -> list[str]:
    return ["simulate", "line-circle", "--controller", controller, "--backend", backend,
            "--no-figures", "--out", out, "--force"]  # fmt: skip


def _wall(cmd: list[str]) -> float:
    """The best of :data:`REPEAT` wall times of ``cmd``."""
    walls = []
    for _ in range(REPEAT):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
        walls.append(time.perf_counter() - start)
    return min(walls)


def vm_seconds(out: str) -> float:
    """Item 3 of the module docstring."""
    best = float("inf")
    for _ in range(REPEAT):
        with tempfile.TemporaryDirectory() as tmp:
            prof = Path(tmp) / "prof.out"
            cmd = [sys.executable, "-m", "cProfile", "-o", str(prof), "-m", "runtime.cli",
                   *_simulate_args("python", "ra-smc", out)]  # fmt: skip
            subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
            stats = pstats.Stats(str(prof)).stats  # type: ignore[attr-defined]
            total = sum(
                row[2]  # tottime
                for (_, _, name), row in stats.items()
                if any(name == f"<built-in method casadi._casadi.{c}>" for c in VM_CALLS)
            )
        best = min(best, total)
    return best


def step_sizes() -> dict[str, int]:
    """Item 5 of the module docstring."""
    plan = make_plan(load_scenario("line-circle"), "ra-smc")
    return {
        "every_option_off": int(plan.step(channels=plan.channels).expand().n_instructions()),
        "every_log_channel": int(plan.step().expand().n_instructions()),
    }


def main() -> dict:
    """The figures of the module docstring."""
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "run")
        subprocess.run(
            [*_formation(), *_simulate_args("c", "ra-smc", out)],
            check=True,
            capture_output=True,
            timeout=600,
        )  # fmt: skip  (compiles or hits the cache)
        walls = {
            b: _wall([*_formation(), *_simulate_args(b, "ra-smc", out)]) for b in ("python", "c")
        }
        all_wall = _wall([*_formation(), *_simulate_args("python", "all", out)])
        vm = vm_seconds(out)
    sc = load_scenario("line-circle")
    funcs = load_model_functions(sc.model)
    run = min((simulate(sc, "ra-smc", funcs, progress=False) for _ in range(REPEAT)),
              key=lambda r: r.seconds)  # fmt: skip
    numpy_s = {c: nl.simulate_numpy(sc, "ra-smc", funcs, calls=c).seconds for c in nl.CALLS}
    return {
        "scenario": "line-circle, 20 s at 1 kHz (20000 periods), 3 robots",
        "wall_ra_smc_s": {b: round(w, 3) for b, w in walls.items()},
        "wall_all_s": round(all_wall, 3),
        "wall_all_per_controller_s": round(all_wall / len(VARIANTS), 3),
        "vm_s": round(vm, 3),
        "python_loop_s": round(run.seconds, 3),
        "numpy_loop_s": {c: round(t, 2) for c, t in numpy_s.items()},
        "numpy_over_python_loop": {c: round(t / run.seconds, 1) for c, t in numpy_s.items()},
        "numpy_over_python_wall": {c: round(t / walls["python"], 1) for c, t in numpy_s.items()},
        "step_instructions": step_sizes(),
        "max_log_difference_0.5s": _agreement(sc, funcs),
    }


def _agreement(sc: Scenario, funcs: ModelFunctions) -> float:
    """The Python backend against the NumPy loop over 0.5 s (their closed loops agree to
    rounding there; ra-smc amplifies rounding later, docs/benchmarks.md)."""
    short = dataclasses.replace(sc, duration=0.5)
    ref = nl.simulate_numpy(short, "ra-smc", funcs, calls="buffer")
    run = simulate(short, "ra-smc", funcs, progress=False)
    return float(f"{max(nl.max_difference(run.log, ref.log).values()):.2e}")


if __name__ == "__main__":
    if sys.argv[1:] == ["sizes"]:  # item 5 alone (docs/run-plan.md)
        from tests.sim.test_step_cost import STEP_84A7EEC

        n = step_sizes()
        print(f"every option off: {n['every_option_off']} SX instructions; the paper's step of "
              f"84a7eec: {STEP_84A7EEC}; every log channel: {n['every_log_channel']}")  # fmt: skip
    else:
        print(json.dumps(main(), indent=2))

"""The Python backend's speed figures (docs/benchmarks.md, "The Python backend's speed").

For line-circle (20 s at 1 kHz, three robots, 20 000 periods):

1. ``python -m runtime.cli simulate line-circle --controller ra-smc --backend B
   --no-figures`` as a subprocess, wall and CPU time (user + system), for B = python and c
   (the best of :data:`REPEAT`; the C backend warmed up once, so its library is cached);
2. ``--controller all`` on the Python backend, per controller (wall and CPU);
3. the time inside CasADi's VM of the Python run: ``python -m cProfile -m runtime.cli
   simulate line-circle --controller ra-smc --backend python --no-figures``, the total
   time of ``casadi._casadi.Function_call`` and ``casadi._casadi._function_buffer_eval``
   (the backend evaluates its chunks through CasADi's buffers), the best of
   :data:`REPEAT`. With ``--against COMMIT`` (e.g. ``84a7eec``, written out by ``git
   archive``; or a folder holding a checkout of one) items 1-3 are also taken for that tree
   by the same Python, the two trees' runs interleaved, so the pair shares the machine's load;
4. the plain NumPy loop of the same closed loop (``tests.oracles.loop.simulate_numpy``,
   ra-smc, the generated functions called the ordinary way, ``plain``, and through
   CasADi's buffers, ``buffer``) against the Python backend's loop (``Run.seconds`` of an
   in-process ``simulate``) and against the wall time of item 1;
5. the size of the team step with every option off (``runtime.sim.plan.RunPlan.step``
   with the channels the backend computes, expanded: ``Function.n_instructions()``), and
   that of the full step (every log channel).

``main() -> dict`` (called by tests/benchmarks/run.py); run directly to print JSON:
``bench_speed.py [--against COMMIT]``, or ``bench_speed.py sizes`` for item 5 alone.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pstats
import resource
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


def _simulate_args(backend: str, controller: str, out: str) -> list[str]:
    return ["-m", "runtime.cli", "simulate", "line-circle", "--controller", controller,
            "--backend", backend, "--no-figures", "--out", out]  # fmt: skip


@dataclasses.dataclass
class Tree:
    """A source tree to time: this one, or a checkout of an older commit (``--against``),
    run by this venv's Python with the tree first on ``PYTHONPATH``, from a scratch folder
    (so that neither tree's working directory shadows the other)."""

    root: Path
    scratch: Path
    runs: int = 0

    def command(self, args: list[str]) -> tuple[list[str], dict[str, str]]:
        """``python ARGS`` for this tree, each run writing to a folder of its own, with
        Python's byte-code cache on as in a user's install (``PYTHONDONTWRITEBYTECODE`` in
        the caller's environment would have every run compile the modules it imports)."""
        env = dict(os.environ, PYTHONPATH=str(self.root))
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        return [sys.executable, *args], env

    def out(self) -> str:
        self.runs += 1
        return str(self.scratch / f"run-{self.runs}")

    def run(self, args: list[str]) -> tuple[float, float]:
        """Wall and CPU seconds (user + system of the child) of one ``python ARGS``."""
        cmd, env = self.command(args)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=900,
                       env=env, cwd=self.scratch)  # fmt: skip
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return wall, cpu

    def simulate(self, backend: str, controller: str) -> tuple[float, float]:
        return self.run(_simulate_args(backend, controller, self.out()))

    def vm(self) -> float:
        """Item 3 of the module docstring, one run."""
        prof = self.scratch / f"prof-{self.runs}.out"
        args = _simulate_args("python", "ra-smc", self.out())
        self.run(["-m", "cProfile", "-o", str(prof), *args])
        stats = pstats.Stats(str(prof)).stats  # type: ignore[attr-defined]
        return float(sum(
            row[2]  # tottime
            for (_, _, name), row in stats.items()
            if any(name == f"<built-in method casadi._casadi.{c}>" for c in VM_CALLS)
        ))  # fmt: skip


def _best(pairs: list[tuple[float, float]]) -> dict[str, float]:
    return {"wall": round(min(w for w, _ in pairs), 3), "cpu": round(min(c for _, c in pairs), 3)}


def paired(trees: dict[str, Tree]) -> dict[str, dict]:
    """Items 1-3 for every tree, the trees' runs interleaved (each repeat runs every tree
    once, so that a change of load hits them alike): the best of :data:`REPEAT`."""
    for t in trees.values():  # the C backend compiles or hits its cache
        t.simulate("c", "ra-smc")
    runs: dict[str, dict[str, list[tuple[float, float]]]] = {
        n: {"python": [], "c": [], "all": [], "vm": []} for n in trees
    }
    for _ in range(REPEAT):
        for name, t in trees.items():
            runs[name]["python"].append(t.simulate("python", "ra-smc"))
            runs[name]["c"].append(t.simulate("c", "ra-smc"))
            runs[name]["all"].append(t.simulate("python", "all"))
            runs[name]["vm"].append((t.vm(), 0.0))
    figures = {}
    for name, r in runs.items():
        every = _best(r["all"])
        figures[name] = {
            "vm_s": round(min(v for v, _ in r["vm"]), 3),
            "ra_smc_python_s": _best(r["python"]),
            "ra_smc_c_s": _best(r["c"]),
            "all_per_controller_s": {k: round(v / len(VARIANTS), 3) for k, v in every.items()},
        }
    return figures


def step_sizes() -> dict[str, int]:
    """Item 5 of the module docstring."""
    plan = make_plan(load_scenario("line-circle"), "ra-smc")
    return {
        "every_option_off": int(plan.step(channels=plan.channels).expand().n_instructions()),
        "every_log_channel": int(plan.step().expand().n_instructions()),
    }


def checkout(against: str, into: Path) -> Path:
    """``against`` itself if it is a folder, else the tree of commit ``against`` of this
    repository, written into ``into`` (``git archive``)."""
    if Path(against).is_dir():
        return Path(against).resolve()
    into.mkdir()
    tar = subprocess.run(["git", "-C", str(REPO), "archive", against], check=True,
                         capture_output=True, timeout=120).stdout  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True, timeout=120)
    return into


def main(against: str | None = None) -> dict:
    """The figures of the module docstring; ``against`` (an older commit, e.g. ``84a7eec``,
    or a checkout of one) adds its items 1-3, taken in the same run."""
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"this_tree": Tree(REPO, Path(tmp) / "new")}
        if against is not None:
            old = checkout(against, Path(tmp) / "tree")
            trees["against"] = Tree(old, Path(tmp) / "old")
        for t in trees.values():
            t.scratch.mkdir()
        figures = paired(trees)
    sc = load_scenario("line-circle")
    funcs = load_model_functions(sc.model)
    run = min((simulate(sc, "ra-smc", funcs, progress=False) for _ in range(REPEAT)),
              key=lambda r: r.seconds)  # fmt: skip
    numpy_s = {c: nl.simulate_numpy(sc, "ra-smc", funcs, calls=c).seconds for c in nl.CALLS}
    wall = figures["this_tree"]["ra_smc_python_s"]["wall"]
    return {
        "scenario": "line-circle, 20 s at 1 kHz (20000 periods), 3 robots",
        **figures,
        "python_loop_s": round(run.seconds, 3),
        "numpy_loop_s": {c: round(t, 2) for c, t in numpy_s.items()},
        "numpy_over_python_loop": {c: round(t / run.seconds, 1) for c, t in numpy_s.items()},
        "numpy_over_python_wall": {c: round(t / wall, 1) for c, t in numpy_s.items()},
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
    elif sys.argv[1:2] == ["--against"] and len(sys.argv) == 3:
        print(json.dumps(main(sys.argv[2]), indent=2))
    elif sys.argv[1:]:
        sys.exit("usage: bench_speed.py [sizes | --against COMMIT-OR-CHECKOUT]")
    else:
        print(json.dumps(main(), indent=2))

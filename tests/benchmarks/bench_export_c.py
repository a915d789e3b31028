"""Embedded C export benchmark: ``fsmc_step`` per follower against the Python runtime.

1. C: ``formation export-c`` (double and float) built with the export's own
   Makefile, ``-O2`` and the strict flags, x86-64; ``fsmc_bench`` times
   ``fsmc_step`` in a C loop over the self-test's golden inputs (one follower,
   ra-smc, 200 000 steps per run, the best and the median of 7 runs); also the
   ``smc`` variant (no fuzzy part), and the double build with the C simulation
   backend's flags (``-O3 -march=native -ffp-contract=off``). Target: at most 2 us
   per step (double, ra-smc, ``-O2``).
2. Python: one follower's step of the Python backend,
   ``runtime.control.sliding_mode.controller_step_function`` of the generated
   ``relative_state`` and ``G_inv`` (Function.load of generated/paper/casadi), one
   ordinary call per step; the best of 3 runs of 2000 steps of the same inputs. The
   ratio Python / C is reported.
3. Footprint (when arm-none-eabi-gcc is installed): ``arm-none-eabi-size`` of the
   float library built for Cortex-M4F (``-Os``), of a linked bare-metal image of
   ``fsmc_example.c`` (newlib-nano, ``--gc-sections``), and the stack of
   ``fsmc_step`` (``-fstack-usage``) there and on x86-64.
4. Equivalence (not a timing): ``fsmc_replay`` of both exports against the Python
   reference (``runtime.export.fsmc_reference_step``, the Python backend's step) on 2000-step
   golden vectors, open loop for every variant and closed loop (line-circle) for both
   followers.

``main() -> dict`` (called by tests/benchmarks/run.py); run directly to print JSON.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from runtime import export as ex
from runtime.base.paths import generated_dir
from runtime.control import fuzzy
from runtime.control.sliding_mode import controller_step_function
from runtime.scenario.spec import load_scenario
from runtime.sim import csim

C_STEPS = 200_000
PY_STEPS = 2000
PY_REPEAT = 3
TARGET_NS = 2000.0


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _compiler_version(cc: str) -> str | None:
    if shutil.which(cc) is None:
        return None
    out = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    return out.splitlines()[0] if out else None


#: The optimisation flags the C simulation backend compiles the same file with.
C_BACKEND_CFLAGS = " ".join(
    f for f in csim.CFLAGS if f not in ("-shared", "-fPIC") and not f.startswith("-std")
)


def _c_timing(folder: Path, variant: str = "ra-smc", cflags: str = "-O2") -> dict:
    build = "build-bench" + "".join(c if c.isalnum() else "_" for c in cflags)
    ex.make(folder, "bench", build=build, variables={"CFLAGS": cflags})
    proc = subprocess.run(
        [str(folder / build / "fsmc_bench"), str(C_STEPS), variant],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    values = dict(line.split() for line in proc.stdout.splitlines() if line.strip())
    return {
        "ns_per_step_min": float(values["ns_per_step_min"]),
        "ns_per_step_median": float(values["ns_per_step_median"]),
        "steps_per_run": int(values["steps"]),
        "errors": int(values["errors"]),
    }


def _instructions_per_step(folder: Path, cflags: str) -> float | None:
    """Instructions per ``fsmc_step`` (ra-smc, with the ``exp`` it calls) under callgrind,
    independent of the machine's load: the difference of a 2000- and a 1000-step run of
    ``fsmc_bench`` (7 runs each) over 7000 steps. ``None`` without valgrind."""
    if shutil.which("valgrind") is None:
        return None
    build = "build-bench" + "".join(c if c.isalnum() else "_" for c in cflags)
    ex.make(folder, "bench", build=build, variables={"CFLAGS": cflags})
    totals = []
    for n in (1000, 2000):
        out = folder / build / f"callgrind.{n}"
        subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                "--toggle-collect=fsmc_step",
                f"--callgrind-out-file={out}",
                str(folder / build / "fsmc_bench"),
                str(n),
                "ra-smc",
            ],
            capture_output=True,
            timeout=600,
            check=True,
        )
        lines = out.read_text().splitlines()
        totals.append(
            next(int(x.split()[1]) for x in lines if x.startswith(("summary:", "totals:")))
        )
    return (totals[1] - totals[0]) / 7000.0


def _python_timing() -> dict:
    """Seconds per follower step of the Python backend's controller step (one CasADi call)."""
    scenario = load_scenario("line-circle")
    defaults = ex.controller_defaults(scenario)
    folder = generated_dir("paper") / "casadi"
    rel_f = ca.Function.load(str(folder / "relative_state.casadi"))
    ginv_f = ca.Function.load(str(folder / "G_inv.casadi"))
    inputs = ex.open_loop_inputs(scenario, PY_STEPS)
    r = np.array([defaults.radius])
    cfg, fz, T = defaults.controller, defaults.fuzzy, defaults.period
    step = controller_step_function(rel_f, ginv_f, T, cfg, fz)
    best = float("inf")
    for _ in range(PY_REPEAT):
        theta = fuzzy.initial_theta(fz)
        start = time.perf_counter()
        for k in range(PY_STEPS):
            lead, fol = inputs.leader[k], inputs.follower[k]
            out = step(lead[:3], lead[3:], fol[:3], fol[3:], inputs.desired[k], theta, r, [0, 0])
            theta = out[3]
        best = min(best, (time.perf_counter() - start) / PY_STEPS)
    return {"us_per_step": best * 1e6, "steps_per_run": PY_STEPS, "runs": PY_REPEAT}


def _stack_of_step(folder: Path, build: str, variables: dict) -> int | None:
    cflags = variables.get("CFLAGS", "-O2") + " -fstack-usage"
    ex.make(folder, "lib", build=build, variables={**variables, "CFLAGS": cflags})
    for su in (folder / build).glob("fsmc_controller.su"):
        for line in su.read_text().splitlines():
            where, size, _kind = line.split("\t")
            if where.endswith(":fsmc_step"):
                return int(size)
    return None


GOLDEN_STEPS = 2000


def _replay(folder: Path, golden: ex.Golden, real: str, variant: str) -> dict:
    """Max error of u (relative to 1 + |u|, over the compared steps) and of the final
    Theta (relative to 1 + max |Theta|): the export against the Python reference."""
    inputs = golden.inputs
    proc = subprocess.run(
        [str(folder / "build" / "fsmc_replay"), variant],
        check=True,
        capture_output=True,
        input=ex.replay_text(inputs.leader, inputs.follower, inputs.desired),
        text=True,
    )
    out = ex.parse_replay(proc.stdout, golden.theta.shape[0])
    check = golden.check(real)
    u_err = np.abs(out.u[check] - golden.u[check]) / (1.0 + np.abs(golden.u[check]))
    scale = 1.0 + np.max(np.abs(golden.theta))
    return {
        "u": float(u_err.max()) if u_err.size else 0.0,
        "theta": float(np.max(np.abs(out.theta - golden.theta)) / scale),
        "steps_compared": int(check.sum()),
    }


def _equivalence(dirs: dict[str, Path]) -> dict:
    """The table of docs/benchmarks.md: open-loop golden vectors for every variant and the
    closed-loop line-circle states of both followers, through both exports."""
    fns = ex.load_controller_model("paper")
    sc = load_scenario("line-circle")
    defaults = ex.controller_defaults(sc)
    for folder in dirs.values():
        ex.make(folder, "replay")
    rows: dict = {}
    for variant in ("ra-smc", "smc", "ra-smc-sat"):
        g = ex.golden_vectors(defaults, fns, GOLDEN_STEPS, variant=variant)
        for real, folder in dirs.items():
            rows[f"open_loop.{variant}.{real}"] = _replay(folder, g, real, variant)
    for f in (0, 1):
        inputs = ex.closed_loop_inputs(sc, GOLDEN_STEPS, f)
        g = ex.golden_vectors(defaults, fns, GOLDEN_STEPS, source=lambda _s, _n, i=inputs: i)
        for real, folder in dirs.items():
            rows[f"closed_loop.follower_{f + 2}.{real}"] = _replay(folder, g, real, "ra-smc")
    return rows


def _footprint(float_dir: Path) -> dict:
    if shutil.which("arm-none-eabi-gcc") is None or shutil.which("arm-none-eabi-size") is None:
        return {"skipped": "arm-none-eabi-gcc not installed (see 'make toolchains')"}
    m4 = {"CROSS_COMPILE": "arm-none-eabi-", "CFLAGS": ex.CORTEX_M4_CFLAGS}
    ex.make(float_dir, "lib", build="build-m4", variables=m4)
    lib = ex.section_sizes(float_dir / "build-m4" / "libfsmc.a", "arm-none-eabi-size")
    ex.make(
        float_dir,
        "example",
        build="build-m4-elf",
        variables={**m4, "LDFLAGS": ex.CORTEX_M4_LDFLAGS},
    )
    elf = float_dir / "build-m4-elf" / "fsmc_example"
    image = ex.section_sizes(elf, "arm-none-eabi-size")[str(elf)]
    return {
        "compiler": _compiler_version("arm-none-eabi-gcc"),
        "cflags": ex.CORTEX_M4_CFLAGS,
        "library_objects": lib,
        "library_total": {k: sum(o[k] for o in lib.values()) for k in ("text", "data", "bss")},
        "example_image": image,
        "example_ldflags": ex.CORTEX_M4_LDFLAGS,
        "fsmc_step_stack_bytes": _stack_of_step(float_dir, "build-m4-su", m4),
    }


def main() -> dict:
    missing = [t for t in ("gcc", "make") if shutil.which(t) is None]
    if missing:
        return {"skipped": f"{', '.join(missing)} not installed"}
    with tempfile.TemporaryDirectory(prefix="bench-export-c-") as tmp:
        dirs = {
            real: ex.export_c(Path(tmp) / real, real=real, verify=False).out_dir
            for real in ex.REALS
        }
        c_double = _c_timing(dirs["double"])
        c_float = _c_timing(dirs["float"])
        c_smc = _c_timing(dirs["double"], "smc")
        c_native = _c_timing(dirs["double"], cflags=C_BACKEND_CFLAGS)
        stack_x86 = _stack_of_step(dirs["double"], "build-su", {"CFLAGS": "-O2"})
        instructions = {
            "double_O2": _instructions_per_step(dirs["double"], "-O2"),
            "double_as_the_c_backend_builds_it": _instructions_per_step(
                dirs["double"], C_BACKEND_CFLAGS
            ),
            "float_O2": _instructions_per_step(dirs["float"], "-O2"),
        }
        footprint = _footprint(dirs["float"])
        equivalence = _equivalence(dirs)
    py = _python_timing()
    c_us = c_double["ns_per_step_min"] / 1000.0
    return {
        "machine": {
            "cpu": _cpu(),
            "cores": _cores(),
            "python": sys.version.split()[0],
            "gcc": _compiler_version("gcc"),
        },
        "c_double_x86_64_O2": c_double,
        "c_float_x86_64_O2": c_float,
        "c_double_x86_64_O2_smc_variant": c_smc,
        "c_double_as_the_c_backend_builds_it": {**c_native, "cflags": C_BACKEND_CFLAGS},
        "python_runtime_per_follower": py,
        "ratio_python_over_c": py["us_per_step"] / c_us,
        "targets": {
            "fsmc_step_double_ns": {
                "value": c_double["ns_per_step_min"],
                "target": TARGET_NS,
                "met": c_double["ns_per_step_min"] <= TARGET_NS,
            },
        },
        "fsmc_step_stack_bytes_x86_64_O2": stack_x86,
        "fsmc_step_instructions_per_step_callgrind": instructions,
        "sizeof": {real: ex.struct_sizes(real, 5) for real in ex.REALS},
        "cortex_m4_float": footprint,
        "equivalence_with_python_reference": equivalence,
    }


def _cores() -> int:
    return os.cpu_count() or 1


if __name__ == "__main__":
    result = main()
    print(json.dumps(result, indent=2))
    sys.exit(0 if all(t["met"] for t in result.get("targets", {}).values()) else 1)

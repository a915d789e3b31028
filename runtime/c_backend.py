"""The C simulation backend: the whole closed loop of a scenario in C.

The C is the exported follower controller (``fsmc_controller.{h,c}`` and the
model's ``relative_state`` / ``G_inv`` of eq. 4-7, rendered from
``templates/fsmc_*.jinja`` by :mod:`runtime.export`, with the scenario's gains and
memberships as its defaults), CasADi's C of :func:`runtime.step.team_plant_function`
(leader tracker, the true d of eq. 8, RK4 of eq. 3) and the loop of
``templates/csim_driver.c.jinja``, which steps ``fsmc_step`` for every follower and
then the plant. It is compiled into a shared library on first use and called once
per run through :mod:`ctypes`.

Same numbers as the Python backend. The Python backend's controller
(:func:`runtime.sliding_mode.controller_step_function`) evaluates every sum in the
order of the template, and the plant is the same CasADi Function; with IEEE double
and no contraction (``-ffp-contract=off``) the two backends agree bit for bit
(tested to 1e-9 on every scenario over the whole horizon).

Cache. A library is kept in a folder named by the SHA-256 of what determines its C
(the generator's sources and templates, the controller defaults, the serialised
model and plant Functions, the CasADi version), of the compiler command and of the
CPU (the library is built with ``-march=native``), under
``$FORMATION_CACHE`` (default ``~/.cache/formation-smc``). A hit renders and
compiles nothing and loads neither Jinja2 nor SymPy; a miss renders the C with
:mod:`runtime.export` (Jinja2, no SymPy) and compiles it with
:mod:`runtime.ccode.compiler` in a staging folder, then renames it into place, so a
half-built entry is never seen.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.base.paths import REPO_ROOT
from runtime.ccode.casadi_c import CASADI_VERSION
from runtime.ccode.compiler import find_compiler, run_compiler
from runtime.model_functions import ModelFunctions
from runtime.outcome import Problem
from runtime.scenario import Scenario
from runtime.sliding_mode import VARIANTS
from runtime.step import LOG_NAMES, layout

#: Sources whose text or constants reach the library's C besides the Functions (the
#: controller's rendering and defaults, the fuzzy grid and the variants of eq. 11-21,
#: the C helpers, the templates): hashed into the cache key.
GENERATOR_SOURCES = (
    "runtime/base/*.py",
    "runtime/ccode/*.py",
    "runtime/fsmc/*.py",
    "runtime/fuzzy.py",
    "runtime/sliding_mode.py",
    "runtime/scenario.py",
    "runtime/c_backend.py",
    "templates/fsmc_controller.c.jinja",
    "templates/fsmc_controller.h.jinja",
    "templates/csim_driver.c.jinja",
)
CFLAGS = ("-O3", "-march=native", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off")
PLANT = "team_plant"
LIBRARY = "libformation_sim.so"
#: formation_sim_run's codes (templates/csim_driver.c.jinja).
_CODES = {0: None, 1: "close", 2: "nonfinite", 3: "memory", 4: "config"}
_loaded: dict[str, ctypes.CDLL] = {}


def cache_dir() -> Path:
    """Where compiled libraries are kept (``$FORMATION_CACHE`` overrides)."""
    env = os.environ.get("FORMATION_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "formation-smc"


def _cpu_tag() -> str:
    """The CPU the library is built for (``-march=native``): a shared cache folder must
    not hand one machine's library to another."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as handle:
            lines = [ln for ln in handle if ln.startswith(("model name", "flags", "Features"))]
        return "".join(sorted(set(lines)))
    except OSError:
        import platform

        return f"{platform.machine()} {platform.processor()}"


def _controller_key(scenario: Scenario, model: str) -> str:
    """What the controller's C takes from the scenario (its defaults, eq. 12, 16, 20, 21)."""
    return repr((model, scenario.name, scenario.controller, scenario.fuzzy,
                 float(scenario.controller_period), float(scenario.radius)))


def cache_key(scenario: Scenario, funcs: ModelFunctions, plant: ca.Function, cc: str) -> str:
    """The SHA-256 (24 hex digits) of everything the library's C and build depend on."""
    h = hashlib.sha256()
    for pattern in GENERATOR_SOURCES:
        for path in sorted(REPO_ROOT.glob(pattern)):
            h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    for part in (CASADI_VERSION, cc, *CFLAGS, _cpu_tag(), _controller_key(scenario, funcs.name),
                 funcs.relative_state.serialize(), funcs.G_inv.serialize(), plant.serialize()):
        h.update(part.encode() + b"\0")
    return h.hexdigest()[:24]


def sources(scenario: Scenario, funcs: ModelFunctions, plant: ca.Function) -> dict[str, str]:
    """``{file name: text}`` of the library: controller, model C, plant C, loop."""
    from runtime.base.banner import banner, template_label
    from runtime.base.templating import render
    from runtime.fsmc.defaults import controller_defaults
    from runtime.fsmc.model import ModelFunctions as ControllerModel
    from runtime.fsmc.render import controller_files

    command = f"formation simulate {scenario.name} --backend c"
    files = controller_files(
        ControllerModel(funcs.name, funcs.relative_state, funcs.G_inv),
        controller_defaults(scenario), "double", command=command,
    )
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{PLANT}.c", {"with_header": True, "casadi_real": "double"})
        gen.add(plant)
        gen.generate(str(Path(tmp)) + os.sep)
        for ext in ("c", "h"):
            files[f"{PLANT}.{ext}"] = (Path(tmp) / f"{PLANT}.{ext}").read_text(encoding="utf-8")
    template = "csim_driver.c.jinja"
    files["csim_driver.c"] = render(
        template, banner=banner("c", f"scenario {scenario.name!r}", template_label(template)),
        plant_header=f"{PLANT}.h",
    )
    return files


def library(scenario: Scenario, funcs: ModelFunctions, plant: ca.Function) -> ctypes.CDLL:
    """The compiled library for this scenario's controller and plant: cached or built now."""
    cc = find_compiler(os.environ.get("CC", "gcc"))
    key = cache_key(scenario, funcs, plant, cc)
    if key in _loaded:
        return _loaded[key]
    root = cache_dir()
    folder = root / key
    lib = folder / LIBRARY
    if not lib.is_file():
        root.mkdir(parents=True, exist_ok=True)
        _build(sources(scenario, funcs, plant), cc, folder)
    _loaded[key] = ctypes.CDLL(str(lib))
    return _loaded[key]


def _build(files: dict[str, str], cc: str, folder: Path) -> None:
    """Compile ``files`` in a staging folder next to ``folder``, then rename it into place."""
    staged = Path(tempfile.mkdtemp(dir=folder.parent, prefix=".build-"))
    try:
        for name, text in files.items():
            (staged / name).write_text(text, encoding="utf-8")
        units = ["csim_driver.c", *(n for n in sorted(files) if n.endswith(".c")
                                    and n not in ("csim_driver.c", "fsmc_controller.c"))]
        cmd = [cc, *CFLAGS, "-I", str(staged), *(str(staged / u) for u in units),
               "-o", str(staged / LIBRARY), "-lm"]
        run_compiler(cmd, f"{cc}: compiling the C backend")
        try:
            os.replace(staged, folder)  # atomic: a half-built cache entry is never seen
        except OSError:
            if not (folder / LIBRARY).is_file():
                raise
    finally:
        if staged.exists():
            shutil.rmtree(staged, ignore_errors=True)


def run(
    scenario: Scenario,
    variant: str,
    funcs: ModelFunctions,
    plant: ca.Function,
    n_periods: int,
    X: np.ndarray,
    ref: np.ndarray,
    store: dict[str, np.ndarray],
    every: int = 1,
) -> tuple[int, Problem | None]:
    """The whole run in C; fills ``store`` like the Python loop, returns (done, problem)."""
    lib = library(scenario, funcs, plant)
    fn = lib.formation_sim_run
    fn.restype = ctypes.c_int
    lay = layout(scenario)
    buffers = [store[n].T for n in LOG_NAMES]  # period-major, written in place
    if not all(b.flags.c_contiguous and b.dtype == np.float64 for b in buffers):
        raise FormationError("internal: the C backend needs period-major float64 log arrays")
    X = np.asfortranarray(X, dtype=float).copy(order="F")
    ref = np.array(ref, dtype=float)
    leader = np.array(lay.leader_index, dtype=np.intc)
    desired = np.ascontiguousarray(scenario.desired(), dtype=float)
    dbl = ctypes.POINTER(ctypes.c_double)
    ptrs = (dbl * len(buffers))(*(b.ctypes.data_as(dbl) for b in buffers))
    done, who, l_bad = ctypes.c_longlong(0), ctypes.c_int(-1), ctypes.c_double(0.0)
    code = fn(
        ctypes.c_longlong(n_periods), ctypes.c_double(scenario.controller_period),
        ctypes.c_int(VARIANTS.index(variant)), ctypes.c_int(lay.n_robots),
        ctypes.c_int(lay.n_followers), leader.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
        desired.ctypes.data_as(dbl), ctypes.c_longlong(every), X.ctypes.data_as(dbl),
        ref.ctypes.data_as(dbl), ptrs,
        ctypes.byref(done), ctypes.byref(who), ctypes.byref(l_bad),
    )
    kind = _CODES.get(code, "memory")
    if kind == "memory":
        raise FormationError("the C backend could not allocate its work arrays")
    if kind == "config":
        raise FormationError("the C backend's controller refused the scenario's gains")
    problem = None
    if kind == "close":
        problem = Problem(done.value, "close", who.value, l_bad.value)
    elif kind == "nonfinite":
        problem = Problem(done.value, "nonfinite", None)
    return done.value, problem

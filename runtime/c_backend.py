"""The C simulation backend: the team step compiled to C, the whole loop in C.

The step Function of :mod:`runtime.step` (leader tracker, every follower's
controller of eq. 16-21, the true d of eq. 8, RK4 of eq. 3) is turned into C by
CasADi's code generator, compiled with the loop of ``runtime/csim/driver.c``
into a shared library on first use, and called once per run through
:mod:`ctypes`. The library is cached in a folder keyed by the SHA-256 of its
sources and compiler command (``$FORMATION_CACHE``, default
``~/.cache/formation-smc``), so a scenario's second run compiles nothing.

Same graph, same operation order, IEEE double without contraction: the C
backend reproduces the CasADi virtual machine of the Python backend to
rounding (tested to 1e-9 on every scenario).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from runtime.errors import FormationError
from runtime.scenario import Scenario

DRIVER = Path(__file__).resolve().parent / "csim" / "driver.c"
CFLAGS = ("-O3", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off")
_CODES = {0: None, 1: "close", 2: "nonfinite", 3: "memory"}
_loaded: dict[str, ctypes.CDLL] = {}


def cache_dir() -> Path:
    """Where compiled step libraries are kept (``$FORMATION_CACHE`` overrides)."""
    env = os.environ.get("FORMATION_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "formation-smc"


def _compiler() -> str:
    cc = shutil.which(os.environ.get("CC", "gcc"))
    if cc is None:
        raise FormationError("--backend c needs a C compiler: 'gcc' not found on PATH")
    return cc


def _generate(step: ca.Function, folder: Path) -> str:
    """CasADi's C of the step Function (``team_step.c`` and its header) into ``folder``."""
    gen = ca.CodeGenerator("team_step.c", {"with_header": True, "casadi_real": "double"})
    gen.add(step)
    gen.generate(str(folder) + os.sep)
    return (folder / "team_step.c").read_text(encoding="utf-8")


def library(step: ca.Function) -> ctypes.CDLL:
    """The compiled library of ``step``: from the cache, or built now.

    The C is generated once into a staging folder next to the cache; its text,
    the driver's and the compiler command make the key. A new entry is compiled
    there and renamed into place (a half-built entry is never seen).
    """
    driver = DRIVER.read_text(encoding="utf-8")
    cc = _compiler()
    root = cache_dir()
    root.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=root) as tmp:
        work = Path(tmp)
        source = _generate(step, work)
        key = hashlib.sha256("\0".join([source, driver, cc, *CFLAGS]).encode()).hexdigest()[:24]
        if key in _loaded:
            return _loaded[key]
        folder = root / key
        lib = folder / "libteam_step.so"
        if not lib.is_file():
            _build(work, driver, cc, folder, lib)
    _loaded[key] = ctypes.CDLL(str(lib))
    return _loaded[key]


def _build(work: Path, driver: str, cc: str, folder: Path, lib: Path) -> None:
    (work / "driver.c").write_text(driver, encoding="utf-8")
    out = work / lib.name
    cmd = [cc, *CFLAGS, "-I", str(work), str(work / "team_step.c"), str(work / "driver.c"),
           "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        first = (proc.stderr or proc.stdout).strip().splitlines()
        raise FormationError(
            f"compiling the C backend failed: {first[0] if first else 'no output'}"
        )
    staged = Path(tempfile.mkdtemp(dir=folder.parent))
    for name in ("team_step.c", "team_step.h", "driver.c", lib.name):
        shutil.copy2(work / name, staged / name)
    try:
        os.replace(staged, folder)  # atomic: a half-built cache entry is never seen
    except OSError:
        shutil.rmtree(staged, ignore_errors=True)
        if not lib.is_file():
            raise


def run(
    step: ca.Function,
    scenario: Scenario,
    n_periods: int,
    X: np.ndarray,
    ref: np.ndarray,
    Theta: np.ndarray,
    store: dict[str, np.ndarray],
    every: int = 1,
) -> tuple[int, object]:
    """The whole run in C; fills ``store`` like the Python loop and returns (done, problem)."""
    from runtime.simulate import _Problem  # the shared stop record

    lib = library(step)
    fn = lib.formation_sim_run
    fn.restype = ctypes.c_int
    names = list(store)
    rows = np.array([store[n].shape[0] for n in names], dtype=np.int64)
    n_logged = store[names[0]].shape[1]
    buffers = [np.zeros((n_logged, int(r))) for r in rows]
    X = np.asfortranarray(X, dtype=float).copy(order="F")
    ref = np.array(ref, dtype=float)
    Theta = np.asfortranarray(Theta, dtype=float).copy(order="F")
    ptrs = (ctypes.POINTER(ctypes.c_double) * len(buffers))(
        *(b.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for b in buffers)
    )
    done = ctypes.c_longlong(0)
    who = ctypes.c_int(-1)
    l_bad = ctypes.c_double(0.0)
    dbl = ctypes.POINTER(ctypes.c_double)
    code = fn(
        ctypes.c_longlong(n_periods), ctypes.c_double(scenario.controller_period),
        ctypes.c_double(scenario.radius), ctypes.c_longlong(every), ctypes.c_int(len(names)),
        rows.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
        ctypes.c_longlong(X.size), ctypes.c_longlong(ref.size), ctypes.c_longlong(Theta.size),
        X.ctypes.data_as(dbl), ref.ctypes.data_as(dbl), Theta.ctypes.data_as(dbl),
        ptrs, ctypes.byref(done), ctypes.byref(who), ctypes.byref(l_bad),
    )
    kind = _CODES.get(code, "memory")
    if kind == "memory":
        raise FormationError("the C backend could not allocate its work arrays")
    for n, buf in zip(names, buffers, strict=True):
        store[n][:, :] = buf.T
    problem = None
    if kind == "close":
        problem = _Problem(done.value - 1, "close", who.value, l_bad.value)
    elif kind == "nonfinite":
        problem = _Problem(done.value, "nonfinite", None)
    return done.value, problem

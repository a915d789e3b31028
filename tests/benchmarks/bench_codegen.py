"""Code generation benchmark: one function of the paper model, evaluated five ways.

For ``formation_terms`` of the paper model (eq. 7: G, L, F, P; 19 scalar inputs,
12 outputs) at the same seeded states (robots 0.3-1.2 m apart, rates ~N(0, 1)):

- per call: SymPy ``lambdify`` (NumPy); the CasADi Function called from Python
  with NumPy arguments; the same through ``Function.buffer()`` (CasADi >= 3.7:
  caller-owned buffers bound once with ``set_arg``/``set_res``, each call only
  refills the input buffer); the compiled C (``generated/paper/c``, gcc -O2)
  called through ctypes; and the compiled C called in a C loop (a small timing
  harness written here, 1e6 calls cycling through the states, ``clock_gettime``);
- a batch of 1e5 states: CasADi ``map`` (serial, and ``thread`` with one thread per
  core; ``openmp`` is used only if CasADi was built with it) called with NumPy
  arrays (the speedup the target refers to: conversions included) and through
  ``Function.buffer()`` (evaluation only), vs a Python loop over the lambdified
  function;
- the wall time of ``formation generate --model paper --out <tmp>`` (a fresh
  process: derivation, audit, code generation, compiling the C and its self-test).

Targets (from the code-generation issue): C >= 50x faster than lambdify per
evaluation, map >= 20x faster than the lambdify loop, generate < 60 s. Times are
the best of several runs (the timeit convention: the least disturbed run):
``PER_CALL_REPEATS`` of each way called from Python, ``REPEATS`` of the rest.
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from derive.formation import derive
from derive.functions import function_specs
from derive.model_file import load_model
from derive.remark4 import analyse
from runtime.base.paths import REPO_ROOT, generated_dir
from runtime.ccode.compiler import compile_shared, find_compiler, library_sources
from runtime.ccode.reals import model_flags

MODEL = "paper"
FUNCTION = "formation_terms"
N_STATES = 256
N_C_CALLS = 1_000_000
N_BATCH = 100_000
REPEATS = 5
#: Runs of each Python-side way (256 calls each, a millisecond for the C through ctypes),
#: the best kept: a call of a few microseconds needs many runs for one undisturbed one.
PER_CALL_REPEATS = 25
SEED = 2024

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "formation_paper.h"

#define N_STATES %(n_states)d
#define N_CALLS %(n_calls)dL
#define N_IN %(n_in)d
#define REPEATS %(repeats)d

static const double states[N_STATES][N_IN] = {
%(states)s
};

static double now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return 1e9 * (double)t.tv_sec + (double)t.tv_nsec;
}

int main(void) {
  double G[4], L[4], F[2], P[2];
  double checksum = 0.0, best = 1e300;
  long i;
  int rep;
  for (rep = 0; rep <= REPEATS; ++rep) { /* rep 0 warms up */
    double t0 = now_ns(), dt;
    for (i = 0; i < N_CALLS; ++i) {
      const double *s = states[i %% N_STATES];
      if (formation_paper_formation_terms(s, s + 3, s + 6, s + 9, s + 12, s + 15, s + 18,
                                          G, L, F, P)) return 1;
      checksum += G[0] + L[3] + F[0] + P[1];
    }
    dt = (now_ns() - t0) / (double)N_CALLS;
    if (rep > 0 && dt < best) best = dt;
  }
  formation_paper_formation_terms(states[0], states[0] + 3, states[0] + 6, states[0] + 9,
                                  states[0] + 12, states[0] + 15, states[0] + 18, G, L, F, P);
  printf("ns_per_call %%.3f\n", best);
  printf("first %%.17g %%.17g %%.17g %%.17g\n", G[0], L[3], F[0], P[1]);
  printf("checksum %%.6g\n", checksum);
  return 0;
}
"""


def _states(rng: np.random.Generator, n: int) -> np.ndarray:
    """Rows [q_i, dq_i, q_k, dq_k, pi_i, pi_k, r]: robots 0.3-1.2 m apart, r = 0.05."""
    rows = np.empty((n, 19))
    for row in rows:
        dist, ang = rng.uniform(0.3, 1.2), rng.uniform(-np.pi, np.pi)
        q_i = [*rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi)]
        q_k = [q_i[0] + dist * np.cos(ang), q_i[1] + dist * np.sin(ang), rng.uniform(-np.pi, np.pi)]
        row[:] = [
            *q_i,
            *rng.normal(size=3),
            *q_k,
            *rng.normal(size=3),
            *rng.normal(size=3),
            *rng.normal(size=3),
            0.05,
        ]
    return rows


def _best_per_call(run: Callable[[], None], calls: int) -> float:
    """Seconds per call: the best of PER_CALL_REPEATS runs of ``run`` (``calls`` calls each)."""
    run()  # warm up
    best = np.inf
    for _ in range(PER_CALL_REPEATS):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best / calls


def _split(x: np.ndarray) -> list[np.ndarray]:
    return [x[0:3], x[3:6], x[6:9], x[9:12], x[12:15], x[15:18], x[18:19]]


def _c_loop(states: np.ndarray, f: ca.Function, work: Path) -> dict:
    c_dir = generated_dir(MODEL) / "c"
    body = ",\n".join("  {" + ", ".join(repr(float(v)) for v in row) + "}" for row in states)
    src = work / "bench_formation_terms.c"
    src.write_text(
        HARNESS
        % {
            "n_states": len(states),
            "n_calls": N_C_CALLS,
            "n_in": 19,
            "repeats": REPEATS,
            "states": body,
        }
    )
    exe = work / "bench_formation_terms"
    cmd = [
        find_compiler(),
        *model_flags("double"),
        "-O2",
        "-I",
        str(c_dir),
        str(src),
        *(str(s) for s in library_sources(c_dir)),
        "-o",
        str(exe),
        "-lm",
    ]
    build = subprocess.run(cmd, capture_output=True, text=True)
    if build.returncode != 0:
        raise RuntimeError(f"building the C timing harness failed:\n{build.stderr}")
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    fields = {line.split()[0]: line.split()[1:] for line in out.splitlines()}
    first = [float(v) for v in fields["first"]]
    G, L, F, P = (np.array(m) for m in f(*_split(states[0])))
    want = [G[0, 0], L[1, 1], F[0, 0], P[1, 0]]
    if not np.allclose(first, want, rtol=1e-12, atol=1e-12):
        raise RuntimeError(f"C harness computes {first}, CasADi {want}")
    return {
        "ns_per_call": float(fields["ns_per_call"][0]),
        "command": " ".join(Path(c).name if c.startswith("/") else c for c in cmd),
    }


def _ctypes_call(states: np.ndarray, work: Path) -> float:
    so = compile_shared(generated_dir(MODEL) / "c", work / "libformation_paper.so", real="double")
    lib = ctypes.CDLL(str(so))
    fn = lib.formation_paper_formation_terms
    ptr = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ptr] * 11
    fn.restype = ctypes.c_int
    outs = [np.zeros(n) for n in (4, 4, 2, 2)]
    out_ptrs = [o.ctypes.data_as(ptr) for o in outs]
    rows = [[p.ctypes.data_as(ptr) for p in _split(np.ascontiguousarray(row))] for row in states]
    keep = [np.ascontiguousarray(row) for row in states]  # noqa: F841 (buffers stay alive)

    def run() -> None:
        for args in rows:
            fn(*args, *out_ptrs)

    return _best_per_call(run, len(states))


def _targets(per_call: dict[str, float], batch: dict, generate_s: float) -> dict:
    c_speedup = per_call["lambdify_s"] / per_call["c_loop_s"]
    return {
        "c_loop_vs_lambdify": {"speedup": c_speedup, "target": 50, "met": c_speedup >= 50},
        "map_vs_lambdify_loop": {
            "speedup": batch["best_map_speedup"],
            "target": 20,
            "met": batch["best_map_speedup"] >= 20,
        },
        "generate_seconds": {"value": generate_s, "target": 60, "met": generate_s < 60},
    }


def main() -> dict:
    spec = load_model(MODEL)
    model = derive(spec)
    fspec = next(s for s in function_specs(model, analyse(model)) if s.name == FUNCTION)
    symbols = [x for a in fspec.inputs for x in a.symbols]
    lam = sp.lambdify(symbols, [o.expr for o in fspec.outputs], modules="numpy")
    f = ca.Function.load(str(generated_dir(MODEL) / "casadi" / f"{FUNCTION}.casadi"))
    states = _states(np.random.default_rng(SEED), N_STATES)
    rows = [tuple(float(v) for v in row) for row in states]
    split_rows = [_split(row) for row in states]

    def run_lambdify() -> None:
        for row in rows:
            lam(*row)

    def run_casadi() -> None:
        for args in split_rows:
            f(*args)

    fb, evaluate = f.buffer()
    x_buf = np.zeros(19)
    for k, part in enumerate(_split(x_buf)):  # contiguous views into x_buf
        fb.set_arg(k, memoryview(part))
    res_bufs = [np.zeros(n) for n in (4, 4, 2, 2)]
    for k, res in enumerate(res_bufs):
        fb.set_res(k, memoryview(res))

    def run_buffer() -> None:
        for row in states:
            x_buf[:] = row
            evaluate()

    x_buf[:] = states[0]
    evaluate()
    if fb.ret() != 0 or not np.allclose(res_bufs[2], np.array(f(*_split(states[0]))[2]).ravel()):
        raise RuntimeError("Function.buffer evaluation disagrees with the plain call")

    with tempfile.TemporaryDirectory(prefix="bench-codegen-") as tmp:
        work = Path(tmp)
        c_loop = _c_loop(states, f, work)
        per_call = {
            "lambdify_s": _best_per_call(run_lambdify, N_STATES),
            "casadi_call_s": _best_per_call(run_casadi, N_STATES),
            "casadi_buffer_s": _best_per_call(run_buffer, N_STATES),
            "c_ctypes_s": _ctypes_call(states, work),
            "c_loop_s": c_loop["ns_per_call"] * 1e-9,
        }
        ratios = {
            f"lambdify_over_{k[:-2]}": per_call["lambdify_s"] / v
            for k, v in per_call.items()
            if k != "lambdify_s"
        }

        batch_states = _states(np.random.default_rng(SEED + 1), N_BATCH)
        batch_rows = [tuple(float(v) for v in row) for row in batch_states]
        batch_args = [np.ascontiguousarray(p) for p in _split(batch_states.T)]  # (size, N)
        t0 = time.perf_counter()
        for row in batch_rows:
            lam(*row)
        loop_s = time.perf_counter() - t0
        flags = (ca.CasadiMeta.compiler_flags() + ca.CasadiMeta.feature_list()).lower()
        openmp = "openmp" in flags
        threads = os.cpu_count() or 1
        # the loop runs once (~15-25 s); under load it is slowed more than the short,
        # best-of-PER_CALL_REPEATS per-call time, so the target uses the smaller of the two
        loop_best_s = min(loop_s, N_BATCH * per_call["lambdify_s"])
        batch: dict = {
            "states": N_BATCH,
            "lambdify_loop_s": loop_s,
            "lambdify_loop_from_best_per_call_s": N_BATCH * per_call["lambdify_s"],
            "openmp_available": openmp,
        }
        variants = [("serial", f.map(N_BATCH, "serial"))]
        variants.append((f"thread_{threads}", f.map(N_BATCH, "thread", threads)))
        if openmp:
            variants.append(("openmp", f.map(N_BATCH, "openmp")))
        best_speedup = 0.0
        # map's buffers: input k is a size_k-by-N matrix, column-major = the (N, size_k)
        # C-order slice of the states; outputs likewise
        sizes = [3, 3, 3, 3, 3, 3, 1]
        offsets = np.cumsum([0, *sizes])
        in_bufs = [
            np.ascontiguousarray(batch_states[:, a:b])
            for a, b in zip(offsets[:-1], offsets[1:], strict=True)
        ]
        out_bufs = [np.zeros((N_BATCH, n)) for n in (4, 4, 2, 2)]
        for name, fm in variants:
            fm(*batch_args)  # warm up
            best = np.inf
            for _ in range(3):
                t0 = time.perf_counter()
                fm(*batch_args)
                best = min(best, time.perf_counter() - t0)
            batch[f"map_{name}_s"] = best
            batch[f"map_{name}_speedup"] = loop_best_s / best
            fbm, evaluate_map = fm.buffer()
            for k, buf in enumerate(in_bufs):
                fbm.set_arg(k, memoryview(buf))
            for k, buf in enumerate(out_bufs):
                fbm.set_res(k, memoryview(buf))
            evaluate_map()
            if fbm.ret() != 0:
                raise RuntimeError(f"map {name} through Function.buffer failed")
            best_buf = np.inf
            for _ in range(3):
                t0 = time.perf_counter()
                evaluate_map()
                best_buf = min(best_buf, time.perf_counter() - t0)
            batch[f"map_{name}_buffer_s"] = best_buf
            batch[f"map_{name}_buffer_speedup"] = loop_best_s / best_buf
            best_speedup = max(best_speedup, loop_best_s / best)
        G_first = np.array(f(*_split(batch_states[0]))[0]).ravel(order="F")
        if not np.allclose(out_bufs[0][0], G_first, rtol=1e-12, atol=1e-12):
            raise RuntimeError("map through Function.buffer disagrees with the plain call")
        batch["best_map_speedup"] = best_speedup

        out = work / "generated-paper"
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "runtime.cli", "generate", "--model", MODEL, "--out", str(out)],
            check=True,
            capture_output=True,
            text=True,
            cwd=REPO_ROOT,
        )
        generate_s = time.perf_counter() - t0

    return {
        "function": f"{MODEL}/{FUNCTION}",
        "per_call": per_call,
        "ratios": ratios,
        "batch": batch,
        "generate": {
            "command": f"formation generate --model {MODEL} --out <tmp>",
            "wall_s": generate_s,
        },
        "c_harness": {"calls": N_C_CALLS, "states": N_STATES, "command": c_loop["command"]},
        "targets": _targets(per_call, batch, generate_s),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(main(), indent=2))

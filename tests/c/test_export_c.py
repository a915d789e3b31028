"""``formation export-c``: the exported C against the Python runtime, on the host.

The export is written and compiled once per module (both real types); the
host tools of the export do the rest: ``fsmc_selftest`` (its own golden
vectors and return codes), ``fsmc_replay`` (any input sequence, printing u,
s, d_hat, the codes and the final Theta) and ``fsmc_example``.

- equivalence: golden vectors of 2000 steps (open loop, every variant) through
  :func:`runtime.export.fsmc_reference_step` (the Python backend's controller step,
  runtime.control.sliding_mode.controller_step_function) and through the C: double within
  1e-9, float within the documented tolerance; the reference against the NumPy
  oracle (tests/oracles/controller.py);
- fuzz: random and extreme inputs never crash the C and give the documented
  codes (in double the same codes as the Python mirror), u and the
  controller unchanged on every error;
- memory: AddressSanitizer + UBSan and Valgrind memcheck runs are clean, the
  library has no writable static data and calls no allocator.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from runtime import cli
from runtime import export as ex
from runtime.base.paths import generated_dir
from runtime.scenario.spec import SCENARIO_DIR, load_scenario

HAVE_CC = shutil.which("gcc") is not None and shutil.which("make") is not None
pytestmark = pytest.mark.skipif(not HAVE_CC, reason="gcc and make are needed to build the export")

REALS = ex.REALS
#: The checks whose float run repeats the double one on the float build (``make bench``);
#: the float build's strict compile and selftest run by default.
DOUBLE_THEN_FLOAT = [pytest.param("double"), pytest.param("float", marks=pytest.mark.slow)]
GOLDEN_STEPS = 2000
CODE = {c.name: c.value for c in ex.CODES}
SANITIZE = "-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"


@pytest.fixture(scope="module")
def fns() -> ex.ControllerModel:
    return ex.load_controller_model("paper")


@pytest.fixture(scope="module")
def defaults() -> ex.ControllerDefaults:
    return ex.controller_defaults(load_scenario("line-circle"))


@pytest.fixture(scope="module")
def exports(tmp_path_factory) -> dict[str, Path]:
    """Both exports, each with build/ holding the library and every host tool."""
    out = {}
    root = tmp_path_factory.mktemp("export")
    for real in REALS:
        result = ex.export_c(root / real, real=real, verify=False)
        ex.make(result.out_dir, "lib", "selftest", "replay", "example")
        out[real] = result.out_dir
    return out


def replay(folder: Path, text: str, variant: str | None = None, build: str = "build"):
    exe = folder / build / "fsmc_replay"
    args = [str(exe)] + ([variant] if variant else [])
    proc = subprocess.run(args, input=text, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "runtime error" not in proc.stderr, proc.stderr
    return ex.parse_replay(proc.stdout, 625), proc


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / (1.0 + np.abs(b)))) if a.size else 0.0


# --------------------------------------------------------------------------- self-test


@pytest.mark.parametrize("real", REALS)
def test_selftest_passes_and_prints_documented_sizes(exports, real):
    proc = subprocess.run(
        [str(exports[real] / "build" / "fsmc_selftest")], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout
    assert re.search(r"^selftest: \d+ passed, 0 failed$", proc.stdout, re.M)
    sizes = ex.struct_sizes(real, 5)
    assert f"sizeof(fsmc_controller) = {sizes['fsmc_controller']}\n" in proc.stdout
    assert f"sizeof(fsmc_config) = {sizes['fsmc_config']}\n" in proc.stdout
    readme = (exports[real] / "README.md").read_text()
    assert f"**{sizes['fsmc_controller']} bytes**" in readme
    assert str(sizes["fsmc_controller"]) in (exports[real] / "fsmc_controller.h").read_text()


def test_example_runs(exports):
    for real in REALS:
        exe = exports[real] / "build" / "fsmc_example"
        assert subprocess.run([str(exe)], timeout=30).returncode == 0


# --------------------------------------------------------------------------- equivalence


def with_leader_input(scenario, n: int) -> ex.GoldenInputs:
    """The open-loop golden inputs with a smooth leader input [alpha_i, beta_i] (m/s^2,
    rad/s^2), so that ra-smc-ff's L(q) u_i term (eq. 7) is exercised."""
    base = ex.open_loop_inputs(scenario, n)
    t = np.arange(n) * float(scenario.controller_period)
    u_i = np.column_stack([0.3 * np.sin(2.1 * t), 1.5 * np.cos(0.7 * t) + 0.5 * np.sin(5.0 * t)])
    return ex.GoldenInputs(
        base.leader, base.follower, base.desired, base.description + ", leader input", u_i
    )


@pytest.fixture(scope="module")
def goldens(fns, defaults) -> dict[str, ex.Golden]:
    out = {
        v: ex.golden_vectors(defaults, fns, GOLDEN_STEPS, variant=v)
        for v in ("ra-smc", "smc", "ra-smc-sat")
    }
    out["ra-smc-ff"] = ex.golden_vectors(
        defaults, fns, GOLDEN_STEPS, variant="ra-smc-ff", source=with_leader_input
    )
    return out


@pytest.mark.parametrize("variant", ["ra-smc", "smc", "ra-smc-sat", "ra-smc-ff"])
@pytest.mark.parametrize("real", DOUBLE_THEN_FLOAT)
def test_golden_vectors(exports, goldens, variant, real):
    g = goldens[variant]
    assert np.all(g.codes == 0)
    inp = g.inputs
    out, _ = replay(
        exports[real],
        ex.replay_text(inp.leader, inp.follower, inp.desired, inp.leader_inputs),
        variant,
    )
    assert out.codes.shape == (GOLDEN_STEPS,) and np.all(out.codes == 0)
    check = g.check(real)
    tol = ex.TOLERANCE[real]
    if real == "double":
        assert check.sum() >= GOLDEN_STEPS - 2  # no |s_q| within 1e-12 of 0
    else:
        assert check.sum() >= 0.95 * GOLDEN_STEPS
    assert rel_err(out.u[check], g.u[check]) <= tol
    assert rel_err(out.s, g.s) <= tol
    assert rel_err(out.d_hat, g.d_hat) <= tol
    scale = 1.0 + np.max(np.abs(g.theta))
    assert np.max(np.abs(out.theta - g.theta)) / scale <= tol
    if variant == "smc":
        assert np.all(out.theta == 0) and np.all(out.d_hat == 0)
    else:
        assert np.max(np.abs(g.theta)) > 1.0  # Theta really adapted


@pytest.mark.parametrize("variant", ["ra-smc", "ra-smc-ff"])
def test_double_is_equivalent_to_rounding(exports, goldens, variant):
    """Not just 1e-9: the double C follows the CasADi step's order of operations (for
    ra-smc-ff, the generated d_0 = L u_i + F of the leader's input too)."""
    g = goldens[variant]
    inp = g.inputs
    out, _ = replay(
        exports["double"],
        ex.replay_text(inp.leader, inp.follower, inp.desired, inp.leader_inputs),
        variant,
    )
    check = g.check("double")
    assert rel_err(out.u[check], g.u[check]) < 1e-11
    assert np.max(np.abs(out.theta - g.theta)) / (1 + np.max(np.abs(g.theta))) < 1e-13


@pytest.mark.parametrize("follower", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_closed_loop_vectors(exports, fns, defaults, follower):
    """The simulator's closed-loop line-circle run (the other golden source): its logged
    states give its logged u through fsmc_reference_step, and the C reproduces them."""
    from runtime.sim.simulate import simulate, with_overrides

    n = 1000
    inputs = ex.closed_loop_inputs(defaults.scenario, n, follower)
    g = ex.golden_vectors(defaults, fns, n, source=lambda sc, k: inputs)
    run = simulate(
        with_overrides(defaults.scenario, duration=n * defaults.period),
        defaults.controller.variant,
        progress=False,
    )
    np.testing.assert_array_equal(g.u, run.log.u[:n, follower])  # the very same step
    text = ex.replay_text(inputs.leader, inputs.follower, inputs.desired)
    for real in REALS:
        out, _ = replay(exports[real], text)
        check = g.check(real)
        assert np.all(out.codes == 0) and check.sum() > 0.8 * n  # sliding: |s| ~ 0
        assert rel_err(out.u[check], g.u[check]) <= ex.TOLERANCE[real]
        scale = 1.0 + np.max(np.abs(g.theta))
        assert np.max(np.abs(out.theta - g.theta)) / scale <= ex.TOLERANCE[real]  # final Theta
        if real == "double":  # every step compared, and the same final Theta
            assert check.all() and rel_err(out.u, g.u) <= 1e-9
            assert np.max(np.abs(out.theta - g.theta)) / scale < 1e-13
        scale = 1 + np.max(np.abs(g.theta))
        assert np.max(np.abs(out.theta - g.theta)) / scale <= ex.TOLERANCE[real]


def test_golden_inputs_have_the_designed_relative_state(fns, defaults):
    inp = ex.open_loop_inputs(defaults.scenario, 400)
    t = np.arange(400) * defaults.period
    l_d, psi_d = defaults.scenario.followers[0].desired
    for k in (0, 57, 199, 399):
        rel = fns.relative(inp.leader[k], inp.follower[k], defaults.radius)
        want_l = l_d + 0.12 + 0.06 * math.sin(1.7 * t[k] + 0.2)
        want_psi = psi_d + 0.5 * math.cos(1.1 * t[k])
        assert rel[0] == pytest.approx(want_l, abs=1e-12)
        assert math.remainder(rel[1] - want_psi, 2 * math.pi) == pytest.approx(0, abs=1e-12)
        assert rel[2] == pytest.approx(0.06 * 1.7 * math.cos(1.7 * t[k] + 0.2), abs=1e-12)
        assert rel[3] == pytest.approx(-0.55 * math.sin(1.1 * t[k]), abs=1e-12)
    assert np.all(inp.desired[200:, 1] > inp.desired[0, 1] + 2.9)  # psi^d turned by pi - 0.2


def test_golden_source_is_one_function(fns, defaults):
    calls = []

    def still(scenario, n):
        calls.append(n)
        base = ex.open_loop_inputs(scenario, 2)
        return ex.GoldenInputs(
            np.repeat(base.leader[:1], n, 0),
            np.repeat(base.follower[:1], n, 0),
            np.repeat(base.desired[:1], n, 0),
            "still",
        )

    g = ex.golden_vectors(defaults, fns, 5, source=still)
    assert calls == [5] and g.inputs.description == "still"
    assert np.all(g.inputs.follower == g.inputs.follower[0]) and np.all(g.codes == 0)


@pytest.mark.parametrize("variant", ["ra-smc", "smc", "ra-smc-sat", "ra-smc-ff"])
def test_fsmc_reference_step_is_the_runtime(fns, defaults, variant):
    """The reference is the Python backend's step bit for bit (runtime.team.layout's team step,
    follower 0 of line-circle, a moving team, a random Theta), and the NumPy oracle's
    numbers to rounding."""
    from runtime.model.functions import load_model_functions
    from runtime.sim.simulate import initial_state
    from runtime.team.layout import initial_step_state, quiet_period, run_constants
    from runtime.team.step import team_step_function
    from tests.oracles.controller import controller_step
    from tests.oracles.feedforward import nominal_d

    sc = defaults.scenario
    cfg = defaults.controller.with_variant(variant)
    d = ex.ControllerDefaults(cfg, defaults.fuzzy, defaults.period, defaults.radius, sc)
    rng = np.random.default_rng(3)
    X = initial_state(sc)
    X[3:, :] = rng.normal(scale=0.3, size=(3, X.shape[1]))
    theta = rng.normal(size=(625, 2 * len(sc.followers)))
    team = team_step_function(sc, cfg, load_model_functions(sc.model))
    state = initial_step_state(sc, X) | {"Theta": theta}
    fixed = run_constants(sc, sc.draw_delta()) | quiet_period(sc)
    out = team.call({"t": 0.0} | state | fixed)
    leader, follower, desired = X[:, sc.leader_indices()[0]], X[:, 1], sc.desired()[0]
    res = ex.fsmc_reference_step(leader, follower, desired, theta[:, :2], d, fns)
    assert res.code == 0
    np.testing.assert_array_equal(res.u, out["u"].full().ravel()[:2])
    np.testing.assert_array_equal(res.s, out["s"].full().ravel()[:2])
    np.testing.assert_array_equal(res.d_hat, out["d_hat"].full().ravel()[:2])
    np.testing.assert_array_equal(res.theta, out["Theta_next"].full()[:, :2])
    rel = fns.relative(leader, follower, d.radius)
    g = fns.g_inv(leader, follower, d.radius)
    d_0 = nominal_d(leader, follower, np.zeros(2), d.radius)  # the team step's u_i = 0
    oracle = controller_step(
        rel[:2], rel[2:], desired, g, theta[:, :2], d.period, cfg, d.fuzzy, d_0
    )
    tol = 1e-6 if cfg.feedforward else 1e-12  # the oracle's d_0 is a central difference
    for got, want in (
        (res.u, oracle.u),
        (res.s, oracle.s),
        (res.d_hat, oracle.d_hat),
        (res.theta, oracle.Theta_next),
    ):
        np.testing.assert_allclose(got, want, rtol=tol, atol=tol)
    assert np.abs(res.u).max() > 0.1
    assert (np.abs(res.theta - theta[:, :2]).max() > 1e-3) == cfg.compensated


# --------------------------------------------------------------------------- fuzz


def fuzz_cases(defaults, seed: int = 11, n_random: int = 240) -> tuple[np.ndarray, list[str]]:
    """(N, 14) inputs and a label per row: random states and every extreme of the brief."""
    rng = np.random.default_rng(seed)
    base = ex.open_loop_inputs(defaults.scenario, 2)
    row0 = np.concatenate([base.leader[0], base.follower[0], base.desired[0]])
    r = defaults.radius
    rows, labels = [], []

    def add(row, label):
        rows.append(np.asarray(row, dtype=float))
        labels.append(label)

    for _ in range(n_random):
        row = row0.copy()
        row[:12] += rng.normal(scale=[0.5, 0.5, 3, 2, 2, 5] * 2)
        row[12:] = [rng.uniform(0.05, 1.0), rng.uniform(-4, 4)]
        add(row, "random")
    specials = [np.nan, np.inf, -np.inf]
    for i in range(14):
        row = row0.copy()
        row[i] = specials[i % 3]
        add(row, "nonfinite" if i < 12 else "nonfinite desired")
    for scale in (1e30, -1e30, 1e150, 1e300, 1e306, 1e307, 1e308):
        for idx in ([3, 4, 5], [9, 10, 11], [3, 10]):
            row = row0.copy()
            row[idx] = scale
            add(row, f"rate {scale:g}")
    for scale in (1e30, 1e155, 1e200, 1e300):
        row = row0.copy()
        row[[0, 6]] = scale, -scale
        add(row, f"position {scale:g}")
    th_k = row0[8]
    for factor in (0.0, 0.5, 1 - 1e-6, 1 + 1e-6, 1.001, 2.0):
        row = row0.copy()
        # follower castor at distance factor * r from the leader's centre
        row[6] = row0[0] + factor * r - r * math.cos(th_k)
        row[7] = row0[1] - r * math.sin(th_k)
        add(row, f"l = {factor} r")
    row = row0.copy()
    row[6:12] = row0[0:6]
    add(row, "follower centre on the leader's")
    row = row0.copy()
    row[6] = row0[0] - r * math.cos(th_k)
    row[7] = row0[1] - r * math.sin(th_k)
    row[9:12] = row0[3:6]
    add(row, "coincident, same velocity")
    add(np.zeros(14), "all zero")
    for _ in range(40):  # good steps in between, so Theta is not zero
        add(row0 + rng.normal(scale=0.01, size=14), "near nominal")
    order = rng.permutation(len(rows))
    return np.array(rows)[order], [labels[i] for i in order]


@pytest.fixture(scope="module")
def fuzz(defaults):
    return fuzz_cases(defaults)


def python_codes(rows: np.ndarray, defaults, fns) -> tuple[np.ndarray, np.ndarray, list]:
    theta = np.zeros((625, 2))
    codes, ls = [], []
    for row in rows:
        res = ex.fsmc_reference_step(row[:6], row[6:12], row[12:], theta, defaults, fns)
        codes.append(res.code)
        with np.errstate(all="ignore"):
            ls.append(
                fns.relative(row[:6], row[6:12], defaults.radius)[0]
                if np.all(np.isfinite(row))
                else np.nan
            )
        theta = res.theta
    return np.array(codes), theta, ls


@pytest.mark.parametrize("real", DOUBLE_THEN_FLOAT)
def test_fuzz_codes(exports, fuzz, defaults, fns, real):
    rows, labels = fuzz
    text = ex.replay_text(rows[:, :6], rows[:, 6:12], rows[:, 12:])
    out, _ = replay(exports[real], text)
    assert out.codes.shape == (len(rows),)
    ok = out.codes == 0
    documented = {c.value for c in ex.CODES}
    assert set(out.codes) <= documented
    # on an error: u is the sentinel and the controller byte-identical
    assert np.all(out.unchanged[~ok])
    assert np.all(out.u[~ok] == [12345.0, -12345.0])
    assert np.all(~out.unchanged[ok])
    assert np.all(np.isfinite(out.u[ok])) and np.all(np.isfinite(out.theta))
    big = 1e300 if real == "double" else 1e30  # squares overflow; above: inf in float
    for label, code, row in zip(labels, out.codes, rows, strict=True):
        if label == "nonfinite" or (real == "float" and np.max(np.abs(row[:12])) > 3.4e38):
            assert code == CODE["FSMC_ERR_NONFINITE_INPUT"], label
        elif label == "nonfinite desired" or (real == "float" and np.max(np.abs(row)) > 3.4e38):
            assert code == CODE["FSMC_ERR_BAD_DESIRED"], label
        elif label in ("l = 0.0 r", "l = 0.5 r", "coincident, same velocity"):
            assert code == CODE["FSMC_ERR_TOO_CLOSE"], label
        elif label in ("l = 1.001 r", "l = 2.0 r", "near nominal"):
            assert code == 0, label
        elif label == f"position {big:g}":
            assert code == CODE["FSMC_ERR_OVERFLOW"], label
        elif label == "rate 1e+30" and real == "float":  # (dl - c)^2 overflows in xi
            assert code == CODE["FSMC_ERR_OVERFLOW"], label
    if real == "double":
        want, theta, ls = python_codes(rows, defaults, fns)
        borderline = np.array([abs(l_ - defaults.radius) < 1e-12 for l_ in ls])
        assert np.array_equal(out.codes[~borderline], want[~borderline])
        assert np.max(np.abs(out.theta - theta)) <= 1e-9 * (1 + np.max(np.abs(theta)))
        # every input-reachable code occurs (G^-1 is finite for every l > r, so
        # FSMC_ERR_SINGULAR is not reached by these inputs; the basis overflows long before
        # u does: overflow of u needs extreme gains, see the config fuzz and the self-test)
        seen = set(out.codes)
        for name in (
            "FSMC_OK",
            "FSMC_ERR_NONFINITE_INPUT",
            "FSMC_ERR_TOO_CLOSE",
            "FSMC_ERR_OVERFLOW",
            "FSMC_ERR_BAD_DESIRED",
        ):
            assert CODE[name] in seen, name


WHITE_BOX = r"""
#include <stdio.h>
#include <string.h>
#include "fsmc_controller.h"
#include "fsmc_selftest_data.h"
/* theta_bound only bounds max |Theta|: a bound at the limit must make fsmc_step
 * take the exact maximum (and then the one-pass path), a bound just below it the
 * two-pass path (u not provably finite); both give the same numbers */
int main(void)
{
  static fsmc_controller a, b;
  fsmc_config cfg;
  fsmc_real ua[2], ub[2];
  int n, bad = 0;
  fsmc_default_config(&cfg);
  fsmc_init(&a, &cfg);
  fsmc_init(&b, &cfg);
  for (n = 0; n < 50; ++n) {
    const fsmc_real *row = fsmc_golden_in[n];
    if (n % 3 == 0) {
      b.theta_bound[n % 2] = FSMC_REAL_MAX_FOR_TEST;
    } else if (n % 3 == 1) {
      b.theta_bound[n % 2] = FSMC_REAL_MAX_FOR_TEST / 2 - FSMC_REAL_MAX_FOR_TEST / 20;
    }
    bad += fsmc_step(&a, row, row + 6, row + 12, fsmc_golden_no_input, ua) != 0;
    bad += fsmc_step(&b, row, row + 6, row + 12, fsmc_golden_no_input, ub) != 0;
    bad += ua[0] != ub[0] || ua[1] != ub[1];
  }
  bad += memcmp(a.theta, b.theta, sizeof a.theta) != 0;
  printf("bad %d\n", bad);
  return bad != 0;
}
"""


@pytest.mark.parametrize("real", DOUBLE_THEN_FLOAT)
def test_theta_bound_rescan_white_box(exports, real, tmp_path):
    src = tmp_path / "white_box.c"
    src.write_text(WHITE_BOX)
    exe = tmp_path / "white_box"
    limit = "FLT_MAX" if real == "float" else "DBL_MAX"
    cmd = [
        "gcc",
        *ex.strict_flags(real),
        "-include",
        "float.h",
        f"-DFSMC_REAL_MAX_FOR_TEST={limit}",
        "-I",
        str(exports[real]),
        str(src),
        str(exports[real] / "build" / "libfsmc.a"),
        "-lm",
        "-o",
        str(exe),
    ]
    subprocess.run(cmd, check=True)
    proc = subprocess.run([str(exe)], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout == "bad 0\n"


# --------------------------------------------------------------------------- memory


@pytest.fixture(scope="module")
def sanitized(exports) -> Path:
    folder = exports["double"]
    try:
        ex.make(
            folder,
            "selftest",
            "replay",
            build="build-asan",
            variables={"CFLAGS": f"-O1 -g {SANITIZE}", "LDFLAGS": SANITIZE},
        )
    except ex.CompileError as exc:  # e.g. no libasan for this compiler
        pytest.skip(f"sanitizer build unavailable: {exc}")
    return folder


def test_sanitizers_selftest_and_fuzz(sanitized, fuzz):
    proc = subprocess.run(
        [str(sanitized / "build-asan" / "fsmc_selftest")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr
    rows, _ = fuzz
    out, proc = replay(
        sanitized, ex.replay_text(rows[:, :6], rows[:, 6:12], rows[:, 12:]), build="build-asan"
    )
    assert "AddressSanitizer" not in proc.stderr
    assert len(out.codes) == len(rows)


@pytest.mark.slow
def test_valgrind_memcheck(exports, fuzz):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed (apt-get install valgrind)")
    for real in REALS:
        cmd = ["valgrind", "-q", "--error-exitcode=99", "--leak-check=full"]
        proc = subprocess.run(
            [*cmd, str(exports[real] / "build" / "fsmc_selftest")],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
    rows, _ = fuzz
    proc = subprocess.run(
        [*cmd, str(exports["double"] / "build" / "fsmc_replay")],
        input=ex.replay_text(rows[:60, :6], rows[:60, 6:12], rows[:60, 12:]),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]


@pytest.mark.parametrize("real", REALS)
def test_no_mutable_static_data_no_allocator(exports, real):
    if shutil.which("nm") is None:
        pytest.skip("nm not installed")
    lib = exports[real] / "build" / "libfsmc.a"
    symbols = subprocess.run(["nm", str(lib)], capture_output=True, text=True).stdout
    kinds = [(m.group(2), m.group(3)) for m in re.finditer(r"^(\S*)\s+(\w) (\S+)$", symbols, re.M)]
    writable = [name for kind, name in kinds if kind in "BbDdCGgSs"]
    assert writable == []
    defined = {name for kind, name in kinds if kind in "TtRr"}
    external = {name for kind, name in kinds if kind == "U"} - defined
    libm = {"exp", "fabs", "fmod", "sin", "cos", "sincos", "atan2", "sqrt"}
    if real == "float":
        libm = {f + "f" for f in libm}
    assert external <= libm | {"memset", "memcpy", "memmove"}


def test_stack_usage_is_static_and_small_and_nothing_recurses(exports):
    ex.make(
        exports["double"],
        "lib",
        build="build-su",
        variables={"CFLAGS": "-O2 -fstack-usage -fcallgraph-info"},
    )
    usage = {}
    for su in (exports["double"] / "build-su").glob("*.su"):
        for line in su.read_text().splitlines():
            where, size, kind = line.split("\t")
            usage[where.rsplit(":", 1)[-1]] = (int(size), kind)
    assert usage["fsmc_step"][1] == "static"  # no VLA, no alloca
    assert usage["fsmc_step"][0] < 4096
    assert all(kind == "static" for _, kind in usage.values())
    # the call graph (gcc -fcallgraph-info) of the library has no cycle
    graph: dict[str, set[str]] = {}
    for ci in (exports["double"] / "build-su").glob("*.ci"):
        for m in re.finditer(
            r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', ci.read_text()
        ):
            graph.setdefault(m.group(1).rsplit(":", 1)[-1], set()).add(
                m.group(2).rsplit(":", 1)[-1]
            )

    def reaches(node: str, target: str, seen: set[str]) -> bool:
        for nxt in graph.get(node, ()):
            if nxt == target or (nxt not in seen and reaches(nxt, target, seen | {nxt})):
                return True
        return False

    assert reaches("fsmc_step", "fsmc_paper_casadi_relative_state", {"fsmc_step"})
    assert reaches("fsmc_step", "fsmc_paper_casadi_G_inv", {"fsmc_step"})
    assert [f for f in graph if reaches(f, f, {f})] == []


# --------------------------------------------------------------------------- the export itself


def test_export_is_deterministic_bannered_and_thin(fns, defaults):
    a = ex.export_files(fns, defaults, "double")
    b = ex.export_files(fns, defaults, "double")
    assert a == b
    for name, text in a.items():
        assert "DO NOT EDIT BY HAND" in "\n".join(text.splitlines()[:6]), name
    c_text = a["fsmc_controller.c"]
    # loops over fixed-size arrays, not 625 unrolled rules
    assert len(c_text.splitlines()) < 800 and not re.search(r"theta\[\d{2,}\]", c_text)
    assert "for (k = 0; k < FSMC_N_HEAD; ++k)" in c_text
    assert "malloc" not in c_text
    assert "fsmc_paper_casadi_relative_state(arg, res, iw, w, 0)" in c_text
    assert "fsmc_paper_casadi_G_inv(arg, res, iw, w, 0)" in c_text
    assert "fsmc_paper_casadi_relative_state_SZ_W" in c_text


def test_float_export_is_float_only(fns, defaults):
    files = ex.export_files(fns, defaults, "float")
    for name in ("fsmc_controller.c", "fsmc_controller.h", "fsmc_paper_casadi.c"):
        ex.check_float_only(files[name], name)
    assert "sinf(" in files["fsmc_paper_casadi.c"] and "expf(" in files["fsmc_controller.c"]
    with pytest.raises(ex.FormationError, match="not float-only"):
        ex.check_float_only("double x = sin(1.0);", "x.c")


def test_model_c_is_the_generators_output(fns):
    """The export's CasADi C is what derive.codegen makes of the checked-in functions."""
    files = ex.model_c_sources(fns, "double", "src")
    text = files["fsmc_paper_casadi.c"]
    assert "#define casadi_f0 CASADI_PREFIX(f0)" in text and "fsmc_paper_casadi_" in text
    body = text.split("/* fsmc_paper_casadi_relative_state:")[1].split("CASADI_SYMBOL")[0]
    generated = (generated_dir("paper") / "c" / "formation_paper_casadi.c").read_text()
    assert body.split("\n", 1)[1].replace("casadi_f0", "casadi_fX") in generated.replace(
        "casadi_f3", "casadi_fX"
    )


def test_scenario_defaults_are_baked_in(tmp_path):
    scen = tmp_path / "mine.toml"
    text = (SCENARIO_DIR / "line-circle.toml").read_text()
    text = text.replace("controller_period = 1e-3", "controller_period = 2e-3")
    text += '\n[controller]\nvariant = "ra-smc-sat"\nkappa = [4.0, 9.0]\nboundary = 0.1\n'
    scen.write_text(text)
    result = ex.export_c(tmp_path / "out", scenario=scen, verify=False)
    c_text = (result.out_dir / "fsmc_controller.c").read_text()
    assert "cfg->period = 0.002;" in c_text
    assert "cfg->kappa[1] = 9.0;" in c_text and "cfg->boundary = 0.1;" in c_text
    assert "cfg->variant = FSMC_VARIANT_RA_SMC_SAT;" in c_text
    data = (result.out_dir / "fsmc_selftest_data.h").read_text()
    assert 'variant "ra-smc-sat"' in data


def test_model_checks(tmp_path):
    with pytest.raises(ex.FormationError, match="l-psi scheme of order 2"):
        ex.load_controller_model("l-l")
    with pytest.raises(ex.FormationError, match="l-psi scheme of order 2"):
        ex.load_controller_model("kinematic")
    with pytest.raises(ex.FormationError, match="unknown model 'no-such-model'"):
        ex.load_controller_model("no-such-model")
    with pytest.raises(ex.FormationError, match="not found"):
        ex.load_controller_model(tmp_path / "no-such-model.toml")
    with pytest.raises(ex.FormationError, match="no follower of the l-l scheme"):
        ex.export_c(tmp_path / "x", model="l-l", scenario="line-circle", verify=False)
    assert not (tmp_path / "x").exists()


def test_cli(tmp_path, capsys):
    out = tmp_path / "lib"
    assert cli.main(["export-c", "--out", str(out), "--real", "float", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["verified"] and report["real"] == "float"
    assert report["sizeof"]["fsmc_controller"] == ex.struct_sizes("float", 5)["fsmc_controller"]
    assert (out / "fsmc_controller.h").is_file() and not (out / "build").exists()
    assert "typedef float fsmc_real;" in (out / "fsmc_controller.h").read_text()
    assert "formation export-c --real float --out DIR" in (out / "README.md").read_text()

    argv = ["export-c", "--out", str(tmp_path / "b"), "--model", "l-l", "--scenario", "line-circle"]
    assert cli.main(argv) == 2
    assert "no follower of the l-l scheme" in capsys.readouterr().err
    assert cli.main(["export-c", "--out", str(tmp_path / "c"), "--scenario", "nope"]) == 2
    assert "no scenario of that name" in capsys.readouterr().err
    assert cli.main(["export-c", "--out", str(tmp_path / "d"), "--no-verify"]) == 0
    assert "not verified" in capsys.readouterr().out
    # an earlier export is replaced; a folder with files formation did not write is refused
    assert cli.main(["export-c", "--out", str(tmp_path / "d"), "--no-verify"]) == 0
    mine = tmp_path / "firmware"
    mine.mkdir()
    (mine / "main.c").write_text("int main(void) { return 0; }\n")
    assert cli.main(["export-c", "--out", str(mine), "--no-verify"]) == 2
    assert "main.c" in capsys.readouterr().err
    assert [p.name for p in mine.iterdir()] == ["main.c"]


# --------------------------------------------------------------------------- config fuzz

CONFIG_HARNESS = r"""
#include <stdio.h>
#include <string.h>
#include "fsmc_controller.h"
/* stdin: "C variant lambda[2] kappa[2] eta[2] gamma[2] boundary period radius centres widths"
 * (fsmc_init), "S alias leader[6] follower[6] desired[2]" (fsmc_step). alias: where u
 * points: 0 its own array, 1 leader, 2 leader + 4, 3 follower + 2, 4 follower + 4,
 * 5 desired. Each step is also run on a copy of the controller with a separate u: the
 * aliased call must give the same code, u and controller, and write nothing else.
 * stdout: "init RC", "step RC U0 U1 UNCHANGED ALIAS_OK" (U of the separate call). */
#define NCFG (11 + 2 * FSMC_N_INPUTS * FSMC_N_LEVELS)
#define S 12345.0
int main(void)
{
  static fsmc_controller c, twin, before;
  fsmc_config cfg;
  double v[NCFG];
  fsmc_real buf[14], orig[14], usep[2], own[2], *u;
  char tag;
  int i, p, j, variant, alias, rc, rc1, ok;
  static const int offset[6] = {-1, 0, 4, 8, 10, 12};
  static const fsmc_real no_input[2] = {0, 0};
  fsmc_default_config(&cfg); /* the fields the harness does not set */
  while (scanf(" %c", &tag) == 1) {
    if (tag == 'C') {
      if (scanf("%d", &variant) != 1) return 2;
      for (i = 0; i < NCFG; ++i) if (scanf("%lf", &v[i]) != 1) return 2;
      for (i = 0; i < 2; ++i) {
        cfg.lambda[i] = (fsmc_real)v[i]; cfg.kappa[i] = (fsmc_real)v[2 + i];
        cfg.eta[i] = (fsmc_real)v[4 + i]; cfg.gamma[i] = (fsmc_real)v[6 + i];
      }
      cfg.boundary = (fsmc_real)v[8]; cfg.period = (fsmc_real)v[9];
      cfg.radius = (fsmc_real)v[10];
      for (p = 0; p < FSMC_N_INPUTS; ++p) {
        for (j = 0; j < FSMC_N_LEVELS; ++j) {
          cfg.centres[p][j] = (fsmc_real)v[11 + p * FSMC_N_LEVELS + j];
          cfg.widths[p][j] = (fsmc_real)v[11 + (FSMC_N_INPUTS + p) * FSMC_N_LEVELS + j];
        }
      }
      cfg.variant = variant;
      printf("init %d\n", fsmc_init(&c, &cfg));
    } else if (tag == 'S') {
      if (scanf("%d", &alias) != 1 || alias < 0 || alias > 5) return 2;
      for (i = 0; i < 14; ++i) {
        if (scanf("%lf", &v[i]) != 1) return 2;
        buf[i] = (fsmc_real)v[i];
      }
      memcpy(orig, buf, sizeof buf);
      memcpy(&twin, &c, sizeof c);
      memcpy(&before, &c, sizeof c);
      usep[0] = (fsmc_real)S; usep[1] = (fsmc_real)-S;
      rc1 = fsmc_step(&twin, orig, orig + 6, orig + 12, no_input, usep);
      own[0] = (fsmc_real)S; own[1] = (fsmc_real)-S;
      u = alias == 0 ? own : buf + offset[alias];
      rc = fsmc_step(&c, buf, buf + 6, buf + 12, no_input, u);
      ok = rc == rc1 && memcmp(&c, &twin, sizeof c) == 0;
      if (rc == FSMC_OK) {
        ok = ok && memcmp(u, usep, sizeof usep) == 0;
        for (i = 0; i < 14; ++i) {
          if (alias == 0 || i < offset[alias] || i > offset[alias] + 1) {
            ok = ok && memcmp(&buf[i], &orig[i], sizeof buf[i]) == 0;
          }
        }
      } else {
        ok = ok && memcmp(buf, orig, sizeof buf) == 0 &&
             (alias != 0 || (own[0] == (fsmc_real)S && own[1] == (fsmc_real)-S));
      }
      printf("step %d %.17g %.17g %d %d\n", rc, (double)usep[0], (double)usep[1],
             memcmp(&before, &c, sizeof c) == 0, ok);
    } else {
      return 2;
    }
  }
  return 0;
}
"""

#: Values a config field is set to: zero, negative, NaN/inf, subnormal, the smallest
#: normal, huge finite, a 2 o^2 that underflows or overflows, ordinary.
CONFIG_SPECIALS = {
    "double": (
        0.0,
        -0.0,
        -1.0,
        np.nan,
        np.inf,
        -np.inf,
        5e-324,
        1e-310,
        2.2250738585072014e-308,
        1e-300,
        1e-160,
        1e-150,
        1e150,
        1e160,
        1e300,
        1.7976931348623157e308,
        0.7,
        3.0,
    ),
    "float": (
        0.0,
        -0.0,
        -1.0,
        np.nan,
        np.inf,
        -np.inf,
        1.401298464324817e-45,
        1e-40,
        1.1754943508222875e-38,
        1e-30,
        1e-20,
        1e-18,
        1e18,
        1e20,
        1e30,
        3.4028234663852886e38,
        0.7,
        3.0,
    ),
}
#: Entries of a state or desired state: subnormal, finite extremes, ordinary.
INPUT_SPECIALS = {
    "double": (
        5e-324,
        -5e-324,
        1e-310,
        0.0,
        -0.0,
        1.7976931348623157e308,
        -1.7976931348623157e308,
        1e154,
        1e200,
    ),
    "float": (
        1.401298464324817e-45,
        -1e-40,
        0.0,
        3.4028234663852886e38,
        -3.4028234663852886e38,
        1e19,
        1e30,
    ),
}
N_CONFIG = 11 + 2 * 4 * 5


def config_values(defaults) -> np.ndarray:
    cc, fz = defaults.controller, defaults.fuzzy
    return np.concatenate(
        [
            cc.lam,
            cc.kappa,
            cc.eta,
            cc.gamma,
            [cc.boundary, defaults.period, defaults.radius],
            fz.centre_array().ravel(),
            fz.width_array().ravel(),
        ]
    )


def expected_init_ok(values: np.ndarray, variant: int, real: str) -> bool:
    """fsmc_init's verdict, computed here: a known variant; every gain, boundary, period,
    radius and width positive and normal in ``real`` (>= the smallest normal, finite),
    and so 2 o^2 of each width; every centre finite."""
    dt = np.float32 if real == "float" else np.float64
    with np.errstate(all="ignore"):
        x = values.astype(dt)
        den = dt(2) * (x[31:] * x[31:])
    tiny = np.finfo(dt).tiny
    positive = np.concatenate([x[:11], x[31:], den])
    return (
        variant in (0, 1, 2, 3)
        and bool(np.all(np.isfinite(x[11:31])))
        and bool(np.all(np.isfinite(positive) & (positive >= tiny)))
    )


def python_defaults(values: np.ndarray, variant: int, defaults, real: str):
    """The Python side's ControllerDefaults of these values, or None if the Python configs
    (ControllerConfig, FuzzyConfig, the export's check_config_normal) refuse them."""
    from runtime.control.fuzzy import FuzzyConfig
    from runtime.control.sliding_mode import VARIANTS, ControllerConfig
    from runtime.fsmc.render import check_config_normal

    if variant not in (0, 1, 2, 3):
        return None
    v = [float(x) for x in values]
    try:
        cc = ControllerConfig(
            VARIANTS[variant], tuple(v[0:2]), tuple(v[2:4]), tuple(v[4:6]), tuple(v[6:8]), v[8]
        )
        fz = FuzzyConfig(
            tuple(tuple(v[11 + 5 * p : 16 + 5 * p]) for p in range(4)),
            tuple(tuple(v[31 + 5 * p : 36 + 5 * p]) for p in range(4)),
        )
        d = ex.ControllerDefaults(cc, fz, v[9], v[10], defaults.scenario)
        check_config_normal(d, real)
    except (ValueError, ex.FormationError):
        return None
    return d


def config_fuzz_cases(defaults, real: str, seed: int = 5, n_configs: int = 260, n_steps: int = 5):
    """[(variant, config values, [(alias, 14 inputs), ...]), ...]: random configs (0 to 3
    fields set to a special value) and steps (nominal, random, subnormal and finite
    extreme entries, a bad desired state), u aliased into the inputs at random."""
    rng = np.random.default_rng(seed)
    base = ex.open_loop_inputs(defaults.scenario, 2)
    row0 = np.concatenate([base.leader[0], base.follower[0], base.desired[0]])
    good = config_values(defaults)
    cs, ins = CONFIG_SPECIALS[real], INPUT_SPECIALS[real]
    cases = []
    for _ in range(n_configs):
        values = good.copy()
        for i in rng.choice(N_CONFIG, size=rng.integers(0, 4), replace=False):
            values[i] = cs[rng.integers(len(cs))]
        variant = int(rng.choice([0, 1, 2, 3, 0, 1, 2, 3, 4, -1]))
        steps = []
        for _ in range(n_steps):
            row = row0 + rng.normal(scale=0.01, size=14)
            kind = rng.integers(7)  # 0, 6: nominal
            if kind == 1:
                row[:12] += rng.normal(scale=[0.5, 0.5, 3, 2, 2, 5] * 2)
            elif kind in (2, 3):
                idx = rng.choice(14, size=rng.integers(1, 4), replace=False)
                row[idx] = [ins[k] for k in rng.integers(len(ins), size=len(idx))]
            elif kind == 4:
                row[12] = rng.choice([-1.0, 0.0, 0.5 * good[10], good[10], 5e-324, np.nan, np.inf])
            elif kind == 5:
                row[rng.integers(12)] = rng.choice([np.nan, np.inf, -np.inf])
            steps.append((int(rng.integers(6)), row))
        cases.append((variant, values, steps))
    return cases


def config_harness_text(cases) -> str:
    lines = []
    for variant, values, steps in cases:
        lines.append(f"C {variant} " + " ".join(repr(float(x)) for x in values))
        lines += [f"S {alias} " + " ".join(repr(float(x)) for x in row) for alias, row in steps]
    return "\n".join(lines) + "\n"


def build_config_harness(
    folder: Path, real: str, build: str, out: Path, extra: tuple[str, ...] = ()
) -> Path:
    src = out / "config_harness.c"
    src.write_text(CONFIG_HARNESS)
    exe = out / f"config_harness_{real}_{build}"
    cmd = [
        "gcc",
        *ex.strict_flags(real),
        *extra,
        "-Wno-double-promotion",
        "-I",
        str(folder),
        str(src),
        str(folder / build / "libfsmc.a"),
        "-lm",
        "-o",
        str(exe),
    ]
    subprocess.run(cmd, check=True)
    return exe


def run_config_harness(exe: Path, text: str):
    proc = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr
    inits, steps = [], []
    for line in proc.stdout.splitlines():
        parts = line.split()
        if parts[0] == "init":
            inits.append(int(parts[1]))
            steps.append([])
        else:
            steps[-1].append(
                (int(parts[1]), float(parts[2]), float(parts[3]), parts[4] == "1", parts[5] == "1")
            )
    return inits, steps


@pytest.mark.parametrize("real", DOUBLE_THEN_FLOAT)
def test_config_fuzz_init_verdict_steps_and_aliasing(exports, defaults, fns, real, tmp_path):
    """Random configs (zero, negative, NaN/inf, subnormal, huge finite fields) and steps
    (subnormal and finite extreme entries, bad desired states), u aliased into the inputs:
    fsmc_init accepts exactly the configs of expected_init_ok and of the Python configs;
    every step gives the code of fsmc_reference_step and, on FSMC_OK, its u to 1e-9
    (double); the aliased call equals the separate one and writes nothing else."""
    cases = config_fuzz_cases(defaults, real)
    exe = build_config_harness(exports[real], real, "build", tmp_path)
    inits, steps = run_config_harness(exe, config_harness_text(cases))
    assert len(inits) == len(cases)
    documented = {c.value for c in ex.CODES}
    n_ok = n_compared = 0
    seen: set[int] = set()
    for (variant, values, rows), rc, got in zip(cases, inits, steps, strict=True):
        want_ok = expected_init_ok(values, variant, real)
        d = python_defaults(values, variant, defaults, real)
        assert rc == (CODE["FSMC_OK"] if want_ok else CODE["FSMC_ERR_BAD_CONFIG"]), values
        assert (d is not None) == want_ok, values
        assert len(got) == len(rows)
        assert all(alias_ok for *_, alias_ok in got)
        if not want_ok:
            assert all(g[0] == CODE["FSMC_ERR_NOT_INITIALISED"] and g[3] for g in got)
            continue
        n_ok += 1
        theta = np.zeros((625, 2))
        for (_, row), (code, u0, u1, unchanged, _) in zip(rows, got, strict=True):
            assert code in documented and code != CODE["FSMC_ERR_NOT_INITIALISED"]
            seen.add(code)
            assert unchanged == (code != 0)
            if code == 0:
                assert math.isfinite(u0) and math.isfinite(u1)
            else:
                assert (u0, u1) == (12345.0, -12345.0)
            if real != "double":
                continue
            res = ex.fsmc_reference_step(row[:6], row[6:12], row[12:], theta, d, fns)
            with np.errstate(all="ignore"):
                l_ = (
                    fns.relative(row[:6], row[6:12], d.radius)[0]
                    if np.all(np.isfinite(row))
                    else np.nan
                )
            if abs(l_ - d.radius) < 1e-12 * (1 + d.radius):
                theta = None if code != res.code else res.theta
                if theta is None:
                    break  # borderline l = r: the two may round apart; Theta then differs
                continue
            assert code == res.code, (values, row)
            if abs(row[13]) > 1e6:
                # |psi^d| > 1e6, far beyond any heading (1e154 ... 1e308 here): the C's exact
                # fmod and the runtime's floor-based wrap_angle_mx to different x_e; the
                # codes agree, u and Theta need not (no further step of this case compared)
                break
            if code == 0:
                n_compared += 1
                np.testing.assert_allclose([u0, u1], res.u, rtol=1e-9, atol=1e-9)
            theta = res.theta
    assert n_ok >= len(cases) // 4
    assert len(cases) - n_ok >= len(cases) // 4
    if real == "double":
        assert n_compared >= 100
        for name in (
            "FSMC_OK",
            "FSMC_ERR_NONFINITE_INPUT",
            "FSMC_ERR_BAD_DESIRED",
            "FSMC_ERR_OVERFLOW",
        ):
            assert CODE[name] in seen, name


@pytest.mark.slow
def test_config_fuzz_under_sanitizers(sanitized, defaults, tmp_path):
    cases = config_fuzz_cases(defaults, "double", seed=6, n_configs=120)
    exe = build_config_harness(
        sanitized, "double", "build-asan", tmp_path, extra=tuple(SANITIZE.split())
    )
    inits, steps = run_config_harness(exe, config_harness_text(cases))
    assert len(inits) == len(cases) and all(ok for s in steps for *_, ok in s)


@pytest.mark.parametrize("real", DOUBLE_THEN_FLOAT)
def test_bad_desired_and_u_overflow_codes(exports, defaults, real, tmp_path):
    """l^d <= r, l^d = 0, NaN and inf l^d or psi^d: FSMC_ERR_BAD_DESIRED, also at l <= r
    (the command is checked before the state); NaN states stay FSMC_ERR_NONFINITE_INPUT;
    kappa = the largest real: u overflows, FSMC_ERR_OVERFLOW (G^-1 is fine there)."""
    base = ex.open_loop_inputs(defaults.scenario, 2)
    row0 = np.concatenate([base.leader[0], base.follower[0], base.desired[0]])
    r = defaults.radius
    rows, want = [], []
    for l_d in (r, 0.5 * r, 0.0, -1.0, np.nan, np.inf, -np.inf):
        row = row0.copy()
        row[12] = l_d
        rows.append(row)
        want.append("FSMC_ERR_BAD_DESIRED")
    for psi_d in (np.nan, np.inf):
        row = row0.copy()
        row[13] = psi_d
        rows.append(row)
        want.append("FSMC_ERR_BAD_DESIRED")
    row = row0.copy()  # follower on the leader (l = 0) and l^d = r
    row[6:12] = row0[0:6]
    row[12] = r
    rows.append(row)
    want.append("FSMC_ERR_BAD_DESIRED")
    row = row0.copy()
    row[3], row[12] = np.nan, r
    rows.append(row)
    want.append("FSMC_ERR_NONFINITE_INPUT")
    row = row0.copy()
    row[12] = r * (1 + 1e-6)  # just beyond r: accepted
    rows.append(row)
    want.append("FSMC_OK")
    arr = np.array(rows)
    out, _ = replay(exports[real], ex.replay_text(arr[:, :6], arr[:, 6:12], arr[:, 12:]))
    assert [int(c) for c in out.codes] == [CODE[w] for w in want]
    values = config_values(defaults)
    values[2] = np.finfo(np.float32 if real == "float" else np.float64).max
    cases = [(0, values, [(0, row0)]), (1, values, [(0, row0)])]
    exe = build_config_harness(exports[real], real, "build", tmp_path)
    inits, steps = run_config_harness(exe, config_harness_text(cases))
    assert inits == [0, 0]
    assert [s[0][0] for s in steps] == [CODE["FSMC_ERR_OVERFLOW"]] * 2


@pytest.mark.parametrize("real", REALS)
def test_fsmc_init_refuses_subnormal_config_entries(exports, defaults, real, tmp_path):
    """Each gain, the boundary, period, radius and one width set to half the smallest
    normal real (subnormal), a width whose 2 o^2 is subnormal or overflows: all refused
    (FSMC_ERR_BAD_CONFIG); the smallest normal value and a zero centre are accepted."""
    dt = np.float32 if real == "float" else np.float64
    tiny = float(np.finfo(dt).tiny)
    good = config_values(defaults)
    cases, want = [], []
    for i in list(range(11)) + [31, 50]:
        for x, ok in ((tiny / 2, False), (tiny, i < 31)):  # a width tiny: 2 o^2 underflows
            values = good.copy()
            values[i] = x
            cases.append((0, values, []))
            want.append(ok)
    for w in (1e-160, 1e160) if real == "double" else (1e-20, 1e20):
        values = good.copy()
        values[40] = w
        cases.append((0, values, []))
        want.append(False)
    values = good.copy()
    values[11:31] = 0.0
    cases.append((0, values, []))
    want.append(True)
    exe = build_config_harness(exports[real], real, "build", tmp_path)
    inits, _ = run_config_harness(exe, config_harness_text(cases))
    assert inits == [CODE["FSMC_OK"] if ok else CODE["FSMC_ERR_BAD_CONFIG"] for ok in want]
    assert [expected_init_ok(v, 0, real) for _, v, _ in cases] == want

"""The PIL boards of runtime/pil/machines.py: equivalence, and the regression gate.

- every board is described as QEMU 7.2 models it (code and RAM regions apart, the
  boot address first, soft-float exactly where there is no FPU);
- line-circle with ra-smc-sat for 0.3 s on the Cortex-M3 (no FPU, float) and on the
  Cortex-M7 (double FPU, double) agrees with the double Python backend to far below
  1e-3 m in l, and what parts first from the host twin is a value computed through
  libm (the memberships' exp in d_hat, the relative state's atan2 in psi), never l
  (the M3 in float in the default run; the full matrix, six boards in float and
  double, is slow);
- ``formation simulate --backend pil --target mps2-an500 --real double`` runs through
  the CLI; ``--target`` without ``--backend pil`` is refused in one line;
- the gate: the instructions per step and code sizes of the tree are within 2 % of
  docs/targets.json (the M4 in float here; every board and real type in the slow
  run), and the gate fails, printing the table of changes, on a firmware whose
  fsmc_step runs an extra loop. Skipped, saying so, without QEMU or the toolchain.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from runtime.model.functions import load_model_functions
from runtime.pil import firmware as fw_module
from runtime.pil import matrix
from runtime.pil.backend import firmware_for
from runtime.pil.equivalence import compare
from runtime.pil.machines import MACHINES
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import with_overrides

from .conftest import TOOLS, need

BASELINE = Path(__file__).resolve().parents[2] / "docs" / "targets.json"
FAST_EQUIVALENCE = [("mps2-an385", "float")]  # the M7 in double: the CLI test, and slow
ALL = [(b, r) for r in matrix.REALS for b in MACHINES]


def test_every_board_is_described_from_qemus_map():
    for m in MACHINES.values():
        (c0, cn), (r0, rn) = m.code, m.ram
        assert c0 + cn <= r0 or r0 + rn <= c0, m.name
        assert ("-mfloat-abi=soft" in m.cflags) == (not m.has_fpu), m.name
        assert m.insns_per_tick >= 1.0 and m.clock_mhz > 0
    assert [m.name for m in MACHINES.values() if m.double_fpu] == ["mps2-an500", "mps3-an547"]
    assert MACHINES["mps2-an505"].code[0] == 0x10000000  # the IoTKit's init-svtor


def _equivalence(board: str, real: str):
    need(*TOOLS)
    sc = with_overrides(load_scenario("line-circle"), duration=0.3)
    return compare(sc, load_model_functions(sc.model), "ra-smc-sat", board, real)


def _check_equivalence(board: str, real: str) -> None:
    e = _equivalence(board, real)
    assert e.periods == 300
    assert e.max_dl_python <= 1e-3  # the acceptance bound
    # float carries ~1e-7 relative error; double only libm's last bits
    assert e.max_dl_python < (1e-6 if real == "float" else 1e-12), e
    assert e.max_dpsi_python < (1e-5 if real == "float" else 1e-12), e
    first = e.first
    if first is not None:
        assert first[0] in ("d_hat", "psi"), e
        assert e.first_period["l"] is None or e.first_period["l"] > first[1], e


@pytest.mark.timeout(240)
@pytest.mark.parametrize("board, real", FAST_EQUIVALENCE)
def test_the_m3_agrees_with_python(board, real):
    _check_equivalence(board, real)


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("board, real", [br for br in ALL if br not in FAST_EQUIVALENCE])
def test_every_board_agrees_with_python(board, real):
    _check_equivalence(board, real)


def _need_matrix() -> None:
    missing = matrix.tools_missing()
    if missing:
        pytest.skip(f"the regression gate needs {', '.join(missing)} (see 'make toolchains')")


def _rows(boards: list[tuple[str, str]]) -> list[matrix.Row]:
    sc = load_scenario("line-circle")
    funcs = load_model_functions(sc.model)
    return [matrix.measure(sc, funcs, b, r, firmware_for(sc, funcs, b, r)) for b, r in boards]


def _gate(rows: list[matrix.Row]) -> tuple[bool, str]:
    found = matrix.changes(matrix.load_baseline(BASELINE), rows)
    return any(c.failed for c in found), matrix.changes_table(found)


@pytest.mark.timeout(240)
def test_the_gate_passes_on_this_tree():
    _need_matrix()
    failed, table = _gate(_rows([("mps2-an386", "float")]))
    print(table)
    assert not failed, "instructions per step or code size rose by more than 2 %:\n" + table


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("board, real", [br for br in ALL if br != ("mps2-an386", "float")])
def test_the_gate_passes_on_every_board(board, real):
    _need_matrix()
    failed, table = _gate(_rows([(board, real)]))
    print(table)
    assert not failed, "instructions per step or code size rose by more than 2 %:\n" + table


EXTRA_LOOP = """static int fsmc_extra_loop(void)
{
  volatile int i;
  for (i = 0; i < 1000; ++i) {
  }
  return i;
}

int fsmc_step("""


@pytest.mark.timeout(240)
def test_the_gate_fails_on_an_extra_loop_in_fsmc_step(monkeypatch, capsys):
    _need_matrix()
    real_files = fw_module.controller_files

    def with_loop(*args, **kwargs):
        files = dict(real_files(*args, **kwargs))
        src = files["fsmc_controller.c"]
        assert src.count("\nint fsmc_step(") == 1
        src = src.replace("\nint fsmc_step(", "\n" + EXTRA_LOOP, 1)
        head = "fsmc_real d_0[2] = {FSMC_ZERO, FSMC_ZERO};"
        assert src.count(head) == 1
        # d_0 stays zero: 0 * 1000
        src = src.replace(
            head, "fsmc_real d_0[2] = {FSMC_ZERO * (fsmc_real)fsmc_extra_loop(), FSMC_ZERO};"
        )
        files["fsmc_controller.c"] = src
        return files

    monkeypatch.setattr(fw_module, "controller_files", with_loop)
    failed, table = _gate(_rows([("mps2-an386", "float")]))
    print(table)
    assert failed
    out = capsys.readouterr().out
    assert "FAIL" in out and "insns_median" in out
    rises = [ln for ln in table.splitlines() if "FAIL" in ln]
    assert any("insns_bench" in ln for ln in rises)
    with capsys.disabled():  # the table the gate prints, in the test's output
        print("\nthe gate on fsmc_step with an extra loop:\n" + table)


def test_target_and_real_are_for_the_pil_backend_only(tmp_path, capsys):
    from runtime.cli import main

    rc = main(["simulate", "line-circle", "--target", "mps2-an385", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc != 0 and len(err.splitlines()) == 1 and "--backend pil only" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.timeout(120)
def test_simulate_on_a_board_in_double_through_the_cli(tmp_path, capsys):
    import json

    from runtime.cli import main

    need(*TOOLS)
    args = ["simulate", "line-circle", "--backend", "pil", "--target", "mps2-an500"]
    args += ["--real", "double", "--controller", "smc", "--duration", "0.02", "--no-figures"]
    rc = main([*args, "--json", "--out", str(tmp_path / "o")])
    assert rc == 0
    metrics = json.loads(capsys.readouterr().out)
    assert [row["controller"] for row in metrics["metrics"]] == ["smc", "smc"]
    manifest = (tmp_path / "o").glob("*")
    assert any(manifest)

"""The truncated compensator (``[fuzzy] truncate``, docs/truncation.md) on the Cortex-M4.

Line-circle with ``truncate = 2`` (16 of 625 rules a step) for 0.2 s in float on QEMU's
mps2-an386: the run agrees with the double Python backend of the same truncated
controller to float's rounding in ``l``, and one ``fsmc_step`` costs under a third of the
full rule base's instructions in docs/targets.json (the committed M4 float row).
Skipped, saying so, without QEMU or the cross toolchain.
"""

from __future__ import annotations

import dataclasses

import pytest

from runtime.model.functions import load_model_functions
from runtime.pil import matrix
from runtime.pil.cost import step_cost
from runtime.pil.equivalence import compare
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import with_overrides

from .conftest import TOOLS, need
from .test_targets import BASELINE

BOARD = "mps2-an386"


def _truncated(k: int, seconds: float):
    sc = load_scenario("line-circle")
    sc = dataclasses.replace(sc, fuzzy=dataclasses.replace(sc.fuzzy, truncate=k))
    return with_overrides(sc, duration=seconds)


@pytest.mark.timeout(240)
def test_the_truncated_controller_on_the_m4_agrees_with_python_and_costs_less():
    need(*TOOLS)
    sc = _truncated(2, 0.2)
    funcs = load_model_functions(sc.model)
    e = compare(sc, funcs, "ra-smc", BOARD, "float")
    assert e.periods == 200
    assert e.max_dl_python < 1e-6 and e.max_dpsi_python < 1e-5, e
    cost, _cal = step_cost(
        sc, funcs, "ra-smc", periods=100, bench_steps=20, target=BOARD, real="float"
    )
    full = matrix.load_baseline(BASELINE)[f"{BOARD}/float"]
    print(f"truncate = 2: {cost.median_closed_loop:.0f} of {full.insns_median:.0f} per step")
    assert cost.median_closed_loop * 3 < full.insns_median
    assert cost.median_closed_loop > 1000  # the step really ran: the SMC part alone is more

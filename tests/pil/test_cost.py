"""Instructions per ``fsmc_step`` on the emulated Cortex-M4 (QEMU ``-icount``), and stack.

- the method: the calibration loop of exactly two instructions per iteration
  measures a slope of 2 instructions per iteration (within one timer tick of 40
  instructions over the difference of the two lengths);
- the figures the export's README and docs/benchmarks.md print (100 periods of
  line-circle, then 1000 bench steps: :data:`runtime.pil.cost.MEASURED_INSNS`,
  :data:`MEASURED_STACK_STEP`) are what a
  fresh measurement gives (the instruction count within 2 %: it depends on the
  compiler and the controller's code; update both places when they change);
- the closed-loop mean agrees with the bench mean, the stack of ``fsmc_step`` fits
  in the firmware's stack with room, and smc costs far less than ra-smc (no fuzzy
  basis, no 625-rule pass).
"""

from __future__ import annotations

import pytest

from runtime.model.functions import load_model_functions
from runtime.pil import cost
from runtime.scenario.spec import load_scenario


def _measure(variant: str, periods: int = 100):
    sc = load_scenario("line-circle")
    return cost.step_cost(sc, load_model_functions(sc.model), variant, periods=periods)


@pytest.fixture(scope="module")
def ra_smc(firmware):
    return _measure("ra-smc")


def test_the_counting_method_on_a_loop_of_known_length(ra_smc):
    _, cal = ra_smc
    n0, n1 = cal.iterations
    assert cal.slope == pytest.approx(
        cost.CALIBRATION_INSNS, abs=2 * cost.INSNS_PER_TICK / (n1 - n0)
    )
    # the loop of n iterations is 2 n instructions plus a handful (call, setup)
    for n, insns in zip(cal.iterations, cal.instructions, strict=True):
        assert abs(insns - 2 * n) <= 2 * cost.INSNS_PER_TICK


def test_the_recorded_ra_smc_cost_is_the_measured_one(ra_smc):
    c, _ = ra_smc
    assert c.bench_mean == pytest.approx(cost.MEASURED_INSNS["ra-smc"], rel=0.02)
    assert c.mean_closed_loop == pytest.approx(c.bench_mean, rel=0.02)
    assert c.stack_step == cost.MEASURED_STACK_STEP["ra-smc"]
    assert 0 < c.stack_step < c.stack_used < c.stack_size / 4
    assert c.steps == 2 * 100


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["smc", "ra-smc-sat", "ra-smc-ff"])
def test_the_recorded_cost_of_the_other_variants(firmware, variant):
    c, _ = _measure(variant)
    assert c.bench_mean == pytest.approx(cost.MEASURED_INSNS[variant], rel=0.02)
    assert c.stack_step == cost.MEASURED_STACK_STEP[variant]
    if variant == "smc":
        assert c.bench_mean < cost.MEASURED_INSNS["ra-smc"] / 5

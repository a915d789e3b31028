"""Cost of ``fsmc_step`` on the target: instructions under QEMU's ``-icount``, stack.

QEMU's ``-icount shift=0`` advances the virtual clock by one nanosecond per
executed guest instruction, deterministically; the board's counter
(:mod:`runtime.pil.machines`: timer 0 of the MPS2 boards, a CMSDK APB timer at
25 MHz, one tick per :data:`INSNS_PER_TICK` instructions; SysTick on the processor
clock elsewhere) then counts one tick per ``1e9 / f`` instructions. The
firmware reads it around every ``fsmc_step`` of a closed-loop run (each call's
ticks kept: protocol ``T``) and around a bench loop of ``n`` steps on a copy of a
follower's controller (protocol ``B``).
The method is checked on a loop of exactly two instructions per iteration
(``subs``; ``bne``, protocol ``C``): the slope between two loop lengths must be
2 instructions per iteration.

What the count does not capture: the cycles per instruction of a real core
(the M4's 1-cycle ALU ops but 2-cycle loads, 14-cycle VDIV/VSQRT, pipeline
refills after taken branches), flash wait states and caches (ART accelerator),
bus contention and interrupts. The time per step at ``f`` MHz is given at one
cycle per instruction, a lower bound of the order of the real figure.

The stack high-water mark comes from painting: the reset handler fills the
stack with a pattern; the lowest word no longer holding it bounds the stack
used by everything since reset, and the stack pointer at the call of
``fsmc_step`` splits off what ``fsmc_step`` itself (with the libm calls) used.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from runtime.base.errors import FormationError
from runtime.model.functions import ModelFunctions
from runtime.pil import protocol
from runtime.pil.backend import Link, firmware_for, run
from runtime.pil.machines import DEFAULT, machine
from runtime.pil.target import Target
from runtime.scenario.spec import Scenario
from runtime.sim.plan import make_plan, with_overrides
from runtime.sim.recording import Recording

#: Board clock of timer 0 (Hz) and, at ``-icount shift=0``, instructions per tick.
TIMER_HZ = 25_000_000
INSNS_PER_TICK = 1_000_000_000 // TIMER_HZ
#: The 1 ms period of the paper's scenarios, and two clocks of Cortex-M4 parts.
CLOCKS_MHZ = (168, 80)
#: Seconds a reply of a cost run may take (a bench loop answers once, at its end).
COST_TIMEOUT = 300.0
#: Instructions per iteration of the firmware's calibration loop (``subs``; ``bne``).
CALIBRATION_INSNS = protocol.CALIBRATION_INSNS_PER_ITERATION
#: Measured instructions per ``fsmc_step`` (bench mean, float, arm-none-eabi-gcc 12
#: ``-O2``, line-circle, QEMU 7.2 ``-icount``) and the stack ``fsmc_step`` used (bytes,
#: painted stack), as printed in the export's README and docs/benchmarks.md:
#: ``tests/benchmarks/bench_pil.py`` measures them and ``tests/pil/test_cost.py`` checks
#: these figures against a fresh measurement.
MEASURED_INSNS = {"ra-smc": 12117, "smc": 1456, "ra-smc-sat": 12127, "ra-smc-ff": 13023}
MEASURED_STACK_STEP = {"ra-smc": 1104, "smc": 1104, "ra-smc-sat": 1104, "ra-smc-ff": 1216}


@dataclass(frozen=True)
class Calibration:
    """The known loop: iterations, instructions measured, and the slope between them."""

    iterations: tuple[int, int]
    instructions: tuple[int, int]
    slope: float


@dataclass(frozen=True)
class StepCost:
    """Instructions of one ``fsmc_step`` of a variant, and the stack it used."""

    variant: str
    steps: int
    mean_closed_loop: float
    max_closed_loop: float
    bench_steps: int
    bench_mean: float
    stack_used: int
    stack_step: int
    stack_size: int
    median_closed_loop: float = 0.0
    machine: str = DEFAULT
    real: str = "float"

    def microseconds(self, mhz: float) -> float:
        """Time per step at ``mhz`` MHz and one cycle per instruction."""
        return self.bench_mean / mhz

    def to_json(self) -> dict:
        out = asdict(self)
        out["us_at_mhz"] = {str(f): round(self.microseconds(f), 2) for f in CLOCKS_MHZ}
        out["share_of_1ms_at_mhz"] = {
            str(f): round(self.microseconds(f) / 1000.0, 4) for f in CLOCKS_MHZ
        }
        return out


def calibrate(
    target: Target,
    iterations: tuple[int, int] = (100_000, 1_000_000),
    insns_per_tick: float = INSNS_PER_TICK,
) -> Calibration:
    """Measure the two-instruction loop at two lengths (under ``-icount``)."""
    insns = tuple(target.calibrate(n) * insns_per_tick for n in iterations)
    slope = (insns[1] - insns[0]) / (iterations[1] - iterations[0])
    return Calibration(iterations, (round(insns[0]), round(insns[1])), slope)


@dataclass
class _Measured:
    stats: dict[str, int] = field(default_factory=dict)
    bench: tuple[int, int] = (0, -1)
    calibration: Calibration | None = None
    trace: list[int] = field(default_factory=list)


def step_cost(
    scenario: Scenario,
    funcs: ModelFunctions,
    variant: str,
    *,
    periods: int = 100,
    bench_steps: int = 1000,
    target: str = DEFAULT,
    real: str = "float",
) -> tuple[StepCost, Calibration]:
    """Run ``periods`` of the scenario with the controllers on the ``-icount`` image of
    board ``target`` (``real`` controllers), then bench ``bench_steps`` steps of
    follower 0's controller from where it is, and measure the calibration loop. The
    closed-loop median and maximum are over the steps the target traced."""
    m = machine(target)
    per_tick = m.insns_per_tick
    sc = with_overrides(scenario, duration=periods * scenario.controller_period)
    plan = make_plan(sc, variant, funcs=funcs, backend="pil", target=target, real=real)
    lay = plan.layout
    rec = Recording(periods, (lay.n_robots, lay.n_followers), 1, None)
    got = _Measured()

    def measure(target: Target) -> None:
        got.stats = target.stats()
        got.trace = target.trace()
        got.bench = target.bench(0, bench_steps)
        got.calibration = calibrate(target, insns_per_tick=per_tick)

    # a bench of soft-float steps is one reply after ~1e8 instructions: minutes on a
    # loaded host, not a hung target
    link = Link(firmware_for(scenario, funcs, target, real), icount=True, timeout=COST_TIMEOUT)
    ending = run(plan, rec, link=link, on_target=measure)
    problem, stop = ending.problem, ending.stop
    if stop is not None or problem is not None or got.calibration is None:
        raise FormationError(f"the cost run of {variant} stopped: {stop or problem}")
    ticks, rc = got.bench
    if rc != 0:
        raise FormationError(f"the bench steps of {variant} returned {rc}")
    stats = got.stats
    steps = stats["steps"]
    total = (stats["ticks_lo"] + (stats["ticks_hi"] << 32)) * per_tick
    traced = np.asarray(got.trace, dtype=float) * per_tick
    cost = StepCost(
        variant=variant,
        steps=steps,
        mean_closed_loop=total / max(steps, 1),
        max_closed_loop=stats["ticks_max"] * per_tick,
        bench_steps=bench_steps,
        bench_mean=ticks * per_tick / bench_steps,
        stack_used=stats["stack_used"],
        stack_step=stats["stack_step"],
        stack_size=stats["stack_size"],
        median_closed_loop=float(np.median(traced)) if traced.size else 0.0,
        machine=target,
        real=real,
    )
    return cost, got.calibration

"""The per-board cost matrix of ``fsmc_step``, its baseline and the regression gate.

For each board of :mod:`runtime.pil.machines` and each real type, :func:`measure`
runs :data:`PERIODS` periods of line-circle with the paper's controller
(:data:`VARIANT`) on the ``-icount`` image (:func:`runtime.pil.cost.step_cost`) and
records:

- instructions per ``fsmc_step``: median and maximum over the closed-loop steps
  (the target keeps each step's count), and the mean of a bench loop after them;
- ``.text``, ``.data``, ``.bss`` of the firmware image, and the ``.text`` of the
  controller alone (``fsmc_controller.c`` and the CasADi file, compiled with the
  image's flags);
- the stack ``fsmc_step`` used and the firmware's high-water mark (painted stack);
- from the maximum, at the board's typical clock and **one cycle per instruction**
  (QEMU counts instructions, not cycles: a lower bound for these single-issue
  pipelines with flash wait states, of the order of the real figure): the time per
  step, its share of the paper's 1 ms period, the largest team whose steps fit in
  1 ms (and in the firmware's RAM), and the fastest rate for one follower.

The project's ``docs/targets.json`` holds the committed rows (the baseline); :func:`changes`
compares fresh rows with it, and the gate fails when any board's instructions per
step or code size rises by more than :data:`TOLERANCE`.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.base.markup import Table, to_markdown
from runtime.model.functions import ModelFunctions
from runtime.pil.cost import step_cost
from runtime.pil.firmware import OPT, Firmware, max_followers
from runtime.pil.machines import MACHINES, machine
from runtime.scenario.spec import Scenario
from runtime.sim.simulate import with_overrides

#: The measurement: line-circle's paper controller over 400 periods (800 steps, all
#: traced), then 200 bench steps.
VARIANT = "ra-smc"
PERIODS = 400
BENCH_STEPS = 200
REALS = ("float", "double")
#: The period the share and the team are judged against [s].
PERIOD = 1e-3
#: Largest relative rise of a gated figure over the baseline.
TOLERANCE = 0.02
#: The figures the gate watches.
GATED = ("insns_median", "insns_max", "insns_bench", "text", "controller_text")
#: The command that measures the matrix and rewrites the baseline and docs/targets.md.
REGENERATE = ".venv/bin/python tests/benchmarks/bench_targets.py --write"


@dataclass(frozen=True)
class Row:
    """One board and real type of the matrix."""

    board: str
    core: str
    real: str
    insns_median: float
    insns_max: float
    insns_bench: float
    text: int
    data: int
    bss: int
    controller_text: int
    stack_step: int
    stack_used: int
    clock_mhz: int
    max_followers: int

    @property
    def key(self) -> str:
        return f"{self.board}/{self.real}"

    @property
    def us_per_step(self) -> float:
        return self.insns_max / self.clock_mhz

    @property
    def share(self) -> float:
        """Share of the 1 ms period one follower's step takes."""
        return self.us_per_step * 1e-6 / PERIOD

    @property
    def team(self) -> int:
        """Followers whose steps fit in one period, within the firmware's RAM."""
        return min(self.max_followers, math.floor(1.0 / self.share))

    @property
    def rate_hz(self) -> float:
        """Fastest controller rate for one follower."""
        return 1e6 / self.us_per_step


def measure(
    scenario: Scenario, funcs: ModelFunctions, board: str, real: str, firmware: Firmware
) -> Row:
    """The row of ``board`` in ``real`` (``firmware``: its build, for the sizes)."""
    m = machine(board)
    sc = with_overrides(scenario, duration=PERIODS * scenario.controller_period)
    c, cal = step_cost(
        sc, funcs, VARIANT, periods=PERIODS, bench_steps=BENCH_STEPS, target=board, real=real
    )
    if abs(cal.slope - 2.0) > 0.01:
        raise FormationError(
            f"{board}: the calibration loop measures {cal.slope:.4f} instructions per "
            "iteration, not 2: the counter's clock is not the one assumed"
        )
    image = sizes(firmware.elf_icount)
    return Row(
        board=board,
        core=m.core,
        real=real,
        insns_median=c.median_closed_loop,
        insns_max=c.max_closed_loop,
        insns_bench=round(c.bench_mean, 1),
        text=image["text"],
        data=image["data"],
        bss=image["bss"],
        controller_text=controller_text(firmware),
        stack_step=c.stack_step,
        stack_used=c.stack_used,
        clock_mhz=m.clock_mhz,
        max_followers=max_followers(m, real, 5),
    )


def controller_text(firmware: Firmware) -> int:
    """``.text`` of ``fsmc_controller.c`` and the CasADi file compiled for the board."""
    m = firmware.machine
    sources = [
        p
        for p in firmware.folder.glob("*.c")
        if p.name == "fsmc_controller.c" or "casadi" in p.name
    ]
    with tempfile.TemporaryDirectory(prefix="fsmc-text-") as tmp:
        objects = []
        for src in sources:
            obj = Path(tmp) / (src.stem + ".o")
            cmd = ["arm-none-eabi-gcc", OPT, *m.cflags.split(), "-ffunction-sections"]
            cmd += ["-fdata-sections", "-ffp-contract=off", "-c", str(src), "-o", str(obj)]
            subprocess.run(cmd, check=True, capture_output=True, timeout=120, cwd=firmware.folder)
            objects.append(obj)
        return sum(sizes(obj)["text"] for obj in objects)


def sizes(path: Path) -> dict[str, int]:
    """``text``, ``data``, ``bss`` of an object or image (``arm-none-eabi-size``)."""
    proc = subprocess.run(
        ["arm-none-eabi-size", str(path)], capture_output=True, text=True, timeout=60
    )
    if proc.returncode != 0:
        raise FormationError(f"arm-none-eabi-size {path}: {proc.stderr.strip()}")
    text, data, bss = proc.stdout.splitlines()[1].split()[:3]
    return {"text": int(text), "data": int(data), "bss": int(bss)}


def tools_missing() -> list[str]:
    """The tools the matrix needs that are not on PATH."""
    tools = ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm", "make", "gcc")
    return [t for t in tools if shutil.which(t) is None]


def load_baseline(path: Path) -> dict[str, Row]:
    """The rows of a baseline file (``docs/targets.json``)."""
    data = json.loads(path.read_text(encoding="utf-8"))
    return {f"{r['board']}/{r['real']}": Row(**r) for r in data["rows"]}


def save_baseline(rows: list[Row], path: Path) -> None:
    doc = {
        "what": "instructions per fsmc_step and sizes per board and real type "
        "(runtime/pil/matrix.py)",
        "command": REGENERATE,
        "scenario": "line-circle",
        "variant": VARIANT,
        "periods": PERIODS,
        "rows": [asdict(r) for r in rows],
    }
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


@dataclass(frozen=True)
class Change:
    key: str
    figure: str
    baseline: float
    now: float

    @property
    def rise(self) -> float:
        return self.now / self.baseline - 1.0 if self.baseline else 0.0

    @property
    def failed(self) -> bool:
        return self.rise > TOLERANCE


def changes(baseline: dict[str, Row], rows: list[Row]) -> list[Change]:
    """Every gated figure of ``rows`` against its baseline row."""
    out = []
    for r in rows:
        base = baseline.get(r.key)
        if base is None:
            raise FormationError(f"{r.key} has no baseline row in docs/targets.json")
        for fig in GATED:
            out.append(Change(r.key, fig, float(getattr(base, fig)), float(getattr(r, fig))))
    return out


def changes_table(found: list[Change]) -> str:
    """The changes as a text table, the failing ones marked."""
    lines = [f"{'board/real':<22} {'figure':<16} {'baseline':>10} {'now':>10} {'change':>8}"]
    for c in found:
        mark = "  FAIL" if c.failed else ""
        lines.append(
            f"{c.key:<22} {c.figure:<16} {c.baseline:>10.0f} {c.now:>10.0f} "
            f"{100 * c.rise:>+7.2f}%{mark}"
        )
    return "\n".join(lines)


def markdown(rows: list[Row]) -> str:
    """The table of docs/targets.md."""
    head = (
        "board", "core", "real", "insns/step median", "max", ".text", ".data", ".bss",
        "controller .text", "stack of fsmc_step", "stack high-water", "clock [MHz]",
        "us/step", "share of 1 ms", "team in 1 ms", "fastest rate [Hz]",
    )  # fmt: skip
    body = tuple(
        (
            r.board, r.core, r.real, f"{r.insns_median:.0f}", f"{r.insns_max:.0f}",
            str(r.text), str(r.data), str(r.bss), str(r.controller_text), str(r.stack_step),
            str(r.stack_used), str(r.clock_mhz), f"{r.us_per_step:.1f}",
            f"{100 * r.share:.1f} %", str(r.team), f"{r.rate_hz:.0f}",
        )
        for r in rows
    )  # fmt: skip
    return to_markdown([Table(head, body)]).rstrip("\n")


__all__ = ["MACHINES", "Row", "changes", "markdown", "measure"]

"""The board matrix of docs/targets.md: cost per board and real type, and equivalence.

1. Cost (:mod:`runtime.pil.matrix`): per board of :mod:`runtime.pil.machines` and real
   type, instructions per ``fsmc_step`` under QEMU's ``-icount`` (median and maximum
   over 400 closed-loop periods of line-circle with ra-smc, bench mean), sizes,
   stack, share of 1 ms at the board's typical clock, team and rate that fit.
2. Equivalence (:mod:`runtime.pil.equivalence`): line-circle with ra-smc-sat for
   0.3 s on each board and real type against the host twin and the Python backend:
   the largest difference of ``l`` and ``psi``, and the first period at which each
   logged quantity parts from the twin's.

Usage::

    .venv/bin/python tests/benchmarks/run.py targets               # both, as JSON
    .venv/bin/python tests/benchmarks/bench_targets.py --markdown  # the cost table
    .venv/bin/python tests/benchmarks/bench_targets.py --equivalence
    .venv/bin/python tests/benchmarks/bench_targets.py --write     # docs/targets.{json,md}

``--write`` measures both and puts the tables into docs/targets.md (inside their
docs-check blocks) and the cost rows into docs/targets.json, the regression gate's
baseline (``tests/pil/test_targets.py``).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from runtime.model.functions import load_model_functions  # noqa: E402
from runtime.pil import matrix  # noqa: E402
from runtime.pil.backend import Link, firmware_for  # noqa: E402
from runtime.pil.equivalence import Equivalence, compare, pil_store  # noqa: E402
from runtime.pil.machines import MACHINES  # noqa: E402
from runtime.scenario.spec import load_scenario  # noqa: E402
from runtime.sim.simulate import with_overrides  # noqa: E402

DOC = REPO / "docs" / "targets.md"
BASELINE = REPO / "docs" / "targets.json"
EQUIVALENCE_SECONDS = 0.3
EQUIVALENCE_VARIANT = "ra-smc-sat"


def cost_rows() -> list[matrix.Row]:
    sc = load_scenario("line-circle")
    funcs = load_model_functions(sc.model)
    rows = []
    for real in matrix.REALS:
        for board in MACHINES:
            fw = firmware_for(sc, funcs, board, real)
            rows.append(matrix.measure(sc, funcs, board, real, fw))
    return rows


def equivalence_rows() -> list[Equivalence]:
    sc = with_overrides(load_scenario("line-circle"), duration=EQUIVALENCE_SECONDS)
    funcs = load_model_functions(sc.model)
    return [
        compare(sc, funcs, EQUIVALENCE_VARIANT, board, real)
        for real in matrix.REALS
        for board in MACHINES
    ]


def equivalence_markdown(rows: list[Equivalence]) -> str:
    lines = [
        "| board | real | max abs(l - l_python) [m] | max abs(psi - psi_python) [rad] "
        "| max abs(l - l_twin) [m] | first period apart from the twin: d_hat, u, s, psi, l |",
        "|---|---|---|---|---|---|",
    ]
    for e in rows:
        first = ", ".join(
            "-" if e.first_period[k] is None else str(e.first_period[k]) for k in e.first_period
        )
        lines.append(
            f"| {e.board} | {e.real} | {e.max_dl_python:.2e} | {e.max_dpsi_python:.2e} "
            f"| {e.max_dl_twin:.2e} | {first} |"
        )
    return "\n".join(lines)


def float_rows() -> list[tuple[str, float, float, float]]:
    """The float controller against double on the paper's four scenarios (ra-smc, their
    full durations): the host twin in float, which is the PIL run's arithmetic (bit for
    bit in l on the M7 and M55, to libm's ulps elsewhere), against the Python backend."""
    from runtime.base.angles import wrap_angle
    from runtime.report.reproduce import PAPER_SCENARIOS
    from runtime.sim.simulate import simulate

    rows = []
    for name, _fig in PAPER_SCENARIOS:
        sc = load_scenario(name)
        funcs = load_model_functions(sc.model)
        fw = firmware_for(sc, funcs, "mps2-an386", "float")
        twin = pil_store(sc, funcs, "ra-smc", Link(fw, "host"))
        log = simulate(sc, "ra-smc", funcs, progress=False).log
        dl = float(np.max(np.abs(twin["l"].T - log.l)))
        dpsi = float(np.max(np.abs(wrap_angle(twin["psi"].T - log.psi))))
        rows.append((name, sc.duration, dl, dpsi))
    return rows


def float_markdown(rows: list[tuple[str, float, float, float]]) -> str:
    lines = [
        "| scenario | duration [s] | max abs(l_float - l_double) [m] "
        "| max abs(psi_float - psi_double) [rad] |",
        "|---|---|---|---|",
    ]
    lines += [f"| {n} | {d:g} | {dl:.2e} | {dpsi:.2e} |" for n, d, dl, dpsi in rows]
    return "\n".join(lines)


def boards_markdown() -> str:
    """The boards: core, FPU, flags, where the image goes, the link and the counter."""
    lines = [
        "| board | core | FPU | arm-none-eabi-gcc flags | code at | RAM at | link | counter "
        "| typical part |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for m in MACHINES.values():
        link = "USART1" if m.uart == "stm32" else "CMSDK UART0"
        counter = "CMSDK timer 0" if m.counter == "cmsdk-timer" else "SysTick"
        lines.append(
            f"| {m.name} | {m.core} | {m.fpu} | `{m.cflags}` "
            f"| 0x{m.code[0]:08X} ({m.code[1] // 1024} KiB) "
            f"| 0x{m.ram[0]:08X} ({m.ram[1] // 1024} KiB) "
            f"| {link} 0x{m.uart_base:08X}, IRQ {m.rx_irq} "
            f"| {counter}, {m.counter_hz / 1e6:g} MHz | {m.part} |"
        )
    return "\n".join(lines)


def replace_block(text: str, flag: str, table: str) -> str:
    """``text`` with the docs-check block whose command ends in ``flag`` holding ``table``."""
    pattern = re.compile(
        r"(<!-- docs-check[^>]*bench_targets\.py "
        + re.escape(flag)
        + r" -->\n)(.*?)(<!-- /docs-check -->)",
        re.S,
    )
    if not pattern.search(text):
        raise SystemExit(f"docs/targets.md has no docs-check block for {flag}")
    return pattern.sub(lambda mt: mt.group(1) + table + "\n" + mt.group(3), text)


def main() -> dict:
    """For tests/benchmarks/run.py: both matrices as JSON."""
    cost = cost_rows()
    eq = equivalence_rows()
    return {
        "cost": {
            r.key: {
                "insns_median": r.insns_median,
                "insns_max": r.insns_max,
                "text": r.text,
                "share_of_1ms": round(r.share, 4),
                "team_in_1ms": r.team,
            }
            for r in cost
        },
        "equivalence": {
            f"{e.board}/{e.real}": {"max_dl_python": e.max_dl_python, "first": str(e.first)}
            for e in eq
        },
    }


def cli() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--boards", action="store_true", help="print the boards' table")
    g.add_argument("--markdown", action="store_true", help="print the cost table")
    g.add_argument(
        "--float", action="store_true", help="print float against double, paper's scenarios"
    )
    g.add_argument("--equivalence", action="store_true", help="print the equivalence table")
    g.add_argument(
        "--write", action="store_true", help="measure both; rewrite docs/targets.{md,json}"
    )
    args = p.parse_args()
    if args.boards:
        print(boards_markdown())
    elif args.markdown:
        print(matrix.markdown(cost_rows()))
    elif args.float:
        print(float_markdown(float_rows()))
    elif args.equivalence:
        print(equivalence_markdown(equivalence_rows()))
    else:
        cost = cost_rows()
        eq = equivalence_rows()
        matrix.save_baseline(cost, BASELINE)
        text = DOC.read_text(encoding="utf-8")
        text = replace_block(text, "--boards", boards_markdown())
        text = replace_block(text, "--markdown", matrix.markdown(cost))
        text = replace_block(text, "--equivalence", equivalence_markdown(eq))
        DOC.write_text(text, encoding="utf-8")
        print(matrix.markdown(cost))
        print(equivalence_markdown(eq))


if __name__ == "__main__":
    cli()

"""Section "beyond the paper" of ``formation reproduce``: the l-l scheme and a first-order
model, each R-A SMC against the sole SMC with the paper's gains and uncertainties.

- ``ll-triangle`` (``runtime/scenarios/ll-triangle.toml``, docs/ll-scheme.md): robot 2
  follows robot 1 in l-psi, robot 3 keeps its distances to robots 1 and 2 (Desai's l-l
  scheme, the paper's reference [11]); for robot 3 the errors are ``l_13 - l_13^d`` and
  ``l_23 - l_23^d`` (both in metres).
- ``line-circle`` on the model ``kinematic`` (velocity inputs, eq. 1; docs/kinematic.md):
  the first-order law (K1)-(K3) with the fuzzy compensator; the leader tracked
  kinematically.

Each case's logs, metrics.json and the figures the section shows (:data:`SHOWN`: the
formation states and the paths) go to ``<out>/beyond-the-paper/<case>/``; the report gets
a table of the second-half RMS errors with the SMC / R-A SMC factor, and the figures.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from runtime.base.markup import Block, Heading, Image, Paragraph, Table
from runtime.results.write import write_results
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import Run, simulate, with_overrides

#: The folder of the section's results, inside the reproduction's output folder.
FOLDER = "beyond-the-paper"
#: Controllers compared.
CONTROLLERS = ("ra-smc", "smc")
#: The figures of each case (:data:`runtime.results.figures.FIGURES`), those the section
#: shows, with their captions.
SHOWN = (("formation_states", "formation states"), ("trajectory", "paths"))


@dataclass(frozen=True)
class Case:
    """One run of the section: a folder name, the scenario, the model it runs on, what it is."""

    name: str
    scenario: str
    model: str | None
    what: str


CASES: tuple[Case, ...] = (
    Case(
        "ll-triangle",
        "ll-triangle",
        None,
        "a triangle mixing the schemes: robot 2 in l-psi to robot 1, robot 3 in l-l to "
        "robots 1 and 2 (errors of robot 3: l_13 and l_23, in m)",
    ),
    Case(
        "line-circle-kinematic",
        "line-circle",
        "kinematic",
        "the paper's §4.1 on the first-order model (velocity inputs, eq. 1; docs/kinematic.md)",
    ),
)


def run_case(
    case: Case,
    out: Path,
    *,
    duration: float | None,
    seed: int | None,
    progress: bool,
    figures: bool = True,
) -> tuple[dict[str, Run], dict]:
    """Both controllers on one case; its results written to ``out/<case.name>/``."""
    scenario = with_overrides(load_scenario(case.scenario), duration=duration, seed=seed)
    if case.model is not None:
        scenario = dataclasses.replace(scenario, model=case.model)
    runs: dict[str, Run] = {}
    for v in CONTROLLERS:
        runs[v] = simulate(scenario, v, progress=progress)
        if runs[v].interrupted:
            raise KeyboardInterrupt
    folder = out / case.name
    shown = tuple(name for name, _ in SHOWN)
    metrics = write_results(runs, folder, figures_too=figures, figure_names=shown)
    return runs, metrics


def _factor(smc: float, ra: float) -> str:
    return f"{smc / ra:.1f}x" if ra > 0 else "-"


def run_beyond_paper(
    out: Path,
    *,
    duration: float | None,
    seed: int | None,
    progress: bool,
    figures: bool = True,
) -> list[Block]:
    """Run every case into ``out/beyond-the-paper/`` and return the report's section
    (``figures=False``: without the figures)."""
    base = out / FOLDER
    blocks: list[Block] = [
        Heading("5. Beyond the paper: the l–l scheme and a first-order model"),
        Paragraph(
            "Two extensions the paper does not simulate, with its gains and uncertainties "
            "(eq. 30, 31): Desai's l-l scheme beside the l-psi one in one team, and the "
            "first-order (kinematic) model with the first-order sliding mode law and the "
            "adaptive fuzzy compensator. R-A SMC against the sole SMC; RMS over the second "
            "half of each run; the factor is SMC's RMS over R-A SMC's."
        ),
    ]
    for case in CASES:
        runs, metrics = run_case(
            case, base, duration=duration, seed=seed, progress=progress, figures=figures
        )
        blocks.append(Heading(f"{case.name}: {case.what}", 3))
        for v, run in runs.items():
            if run.stop:
                blocks.append(
                    Paragraph(f"**{v} stopped at t = {run.stop.time:.3f} s: {run.stop.reason}**")
                )
        by: dict[int, dict[str, dict]] = {}
        for row in metrics["metrics"]:
            by.setdefault(int(row["follower"]), {})[row["controller"]] = row
        rows = []
        for fid, rs in sorted(by.items()):
            ra, smc = rs.get("ra-smc"), rs.get("smc")
            if ra is None or smc is None:
                continue
            rows.append(
                (
                    str(fid),
                    f"{ra['rms_l']:.2e}",
                    f"{smc['rms_l']:.2e}",
                    _factor(smc["rms_l"], ra["rms_l"]),
                    f"{ra['rms_psi']:.2e}",
                    f"{smc['rms_psi']:.2e}",
                    _factor(smc["rms_psi"], ra["rms_psi"]),
                    f"{ra['d_ratio_1']:.2f} / {ra['d_ratio_2']:.2f}",
                )
            )
        blocks.append(
            Table(
                (
                    "follower",
                    "RMS e_1 R-A SMC",
                    "RMS e_1 SMC",
                    "SMC / R-A",
                    "RMS e_2 R-A SMC",
                    "RMS e_2 SMC",
                    "SMC / R-A",
                    "d ratio 1 / 2 (R-A SMC)",
                ),
                tuple(rows),
            )
        )
        prefix = runs[CONTROLLERS[0]].log.scenario
        for key, caption in SHOWN:
            path = base / case.name / f"{prefix}_{key}.png"
            if path.exists():
                blocks.append(Image(path, f"{case.name}: {caption}"))
    return blocks

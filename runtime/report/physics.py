"""``formation reproduce --physics``: the paper's four scenarios on a physics engine.

For every scenario of the reproduction, R-A SMC and SMC run again with
``plant = "mujoco"`` in the C loop over MuJoCo's C API (:mod:`runtime.sim.plants.mujoco_c`,
the Python loop's numbers; :mod:`runtime.sim.plants`: the default robot of docs/physics.md,
the same Delta draws of eq. 30, pi of eq. 31 as forces), their results (logs, figures,
the team's MJCF) written to ``<out>/physics/<scenario>/``. The section sets each
follower's second-half RMS errors on MuJoCo beside those of eq. (3), says whether the
paper's claim (R-A SMC below SMC, for l and psi) still holds there and, where a run
stopped, why (its stop reason: a contact, a wheel slipping, a tipped robot, ``l <= r``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from runtime.base.markup import Block, Heading, Image, Paragraph, Table
from runtime.report.reproduce import ScenarioResult
from runtime.results.metrics import follower_metrics
from runtime.results.write import write_results
from runtime.sim.simulate import Run, simulate

FOLDER = "physics"
CONTROLLERS = ("ra-smc", "smc")


def _rms(run: Run) -> tuple[np.ndarray, np.ndarray]:
    if run.log.n_samples < 2:
        nan = np.full(len(run.log.follower_ids), np.nan)
        return nan, nan
    with np.errstate(all="ignore"):
        m = follower_metrics(run.log)
    return np.asarray(m["rms_l"]), np.asarray(m["rms_psi"])


def _claim(ra: Run, smc: Run, f: int) -> str:
    """Whether R-A SMC beats SMC for follower ``f`` on MuJoCo, or why it cannot be said."""
    stopped = [f"{v} stopped at t = {r.stop.time:.2f} s" for v, r in (("R-A SMC", ra), ("SMC", smc))
               if r.stop is not None]  # fmt: skip
    if stopped:
        return "not assessed: " + "; ".join(stopped)
    (l_ra, p_ra), (l_smc, p_smc) = _rms(ra), _rms(smc)
    holds = bool(l_ra[f] < l_smc[f] and p_ra[f] < p_smc[f])
    return "holds" if holds else "does not hold"


def physics_section(
    results: list[ScenarioResult], out: Path, *, progress: bool, figures: bool = True
) -> list[Block]:
    """Run the reproduction's scenarios on MuJoCo into ``out/physics/`` and return the
    report's section "on a physics engine"; ``figures=False`` writes the logs, metrics
    and MJCF without the figures (and the section without its images)."""
    blocks: list[Block] = [
        Heading("On a physics engine (MuJoCo)"),
        Paragraph(
            "The paper's four scenarios again, the robots now torque-driven bodies on "
            "MuJoCo: a chassis on two wheels and castors, rolling by friction, colliding by "
            "contact (docs/physics.md: the default robot, u = [alpha, beta] as wheel "
            "torques through the nominal m and J, Delta as true against nominal mass and "
            "inertia, pi as forces). RMS over the second half of what each run logged; "
            "a run that stopped is cut there, with its reason."
        ),
    ]
    for r in results:
        runs: dict[str, Run] = {}
        for v in CONTROLLERS:
            runs[v] = simulate(r.scenario, v, progress=progress, plant="mujoco", backend="c")
            if runs[v].interrupted:
                raise KeyboardInterrupt
        folder = out / FOLDER / r.scenario.name
        write_results(runs, folder, figures_too=figures)
        blocks.append(Heading(f"{r.scenario.name} ({r.figures_of_paper}) on MuJoCo", 3))
        for v, run in runs.items():
            if run.stop is not None:
                blocks.append(
                    Paragraph(f"**{v} stopped at t = {run.stop.time:.3f} s: {run.stop.reason}**")
                )
        model = {v: _rms(r.runs[v]) for v in CONTROLLERS if v in r.runs}
        physics = {v: _rms(runs[v]) for v in CONTROLLERS}
        rows = []
        for f, fid in enumerate(r.scenario.follower_ids):
            row = [str(fid)]
            for v in CONTROLLERS:
                eq3 = f"{model[v][0][f]:.2e}" if v in model else "-"
                row += [eq3, f"{physics[v][0][f]:.2e}"]
            row.append(_claim(runs["ra-smc"], runs["smc"], f))
            rows.append(tuple(row))
        blocks.append(
            Table(
                (
                    "follower",
                    "RMS e_l R-A SMC eq. (3)",
                    "RMS e_l R-A SMC MuJoCo",
                    "RMS e_l SMC eq. (3)",
                    "RMS e_l SMC MuJoCo",
                    "R-A SMC beats SMC on MuJoCo",
                ),
                tuple(rows),
            )
        )
        picture = folder / f"{r.scenario.name}_trajectory.png"
        if picture.exists():
            blocks.append(Image(picture, f"{r.scenario.name} on MuJoCo: paths"))
    blocks.append(
        Paragraph(
            "Why the claim cannot be assessed where a run stopped: from §4's initial poses "
            "the controllers ask for accelerations beyond what a wheel's friction transmits "
            "(docs/physics.md, 'the paper's line-circle'); the wheels spin, the followers "
            "fall behind their targets and meet each other or their leader."
        )
    )
    return blocks

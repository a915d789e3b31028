"""``formation reproduce``: the audit, the paper's four scenarios, one report.

The report sets the paper's claims (§4) beside our numbers:

- R-A SMC beats the sole SMC (Fig. 6): second-half RMS formation error of
  R-A SMC below SMC's, for l and for psi, for every follower;
- the fuzzy compensator tracks d (Fig. 9): ``RMS(d_hat - d) / RMS(d)`` over the
  second half, per component (0 perfect, 1 no compensation); we call it
  tracking below :data:`TRACKS_BELOW`;
- the formation is reached (Fig. 5, 10-12): second-half peak errors of R-A SMC
  below :data:`REACHED_L` and :data:`REACHED_PSI`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from runtime.base.progress import Steps
from runtime.control.sliding_mode import VARIANTS
from runtime.model.loader import load_model
from runtime.report.beyond_paper import run_beyond_paper
from runtime.report.feedforward import feedforward_section
from runtime.results.write import write_results
from runtime.scenario.spec import Scenario, load_scenario
from runtime.sim.simulate import Run, simulate, with_overrides

PAPER_SCENARIOS: tuple[tuple[str, str], ...] = (
    ("line-circle", "Fig. 5-9"),
    ("triangle-circle", "Fig. 10"),
    ("line-sine", "Fig. 11"),
    ("pentagon-line", "Fig. 12"),
)
#: Report sections beyond the paper, ``(results, out) -> blocks``, after section 3.
EXTENSIONS = (feedforward_section,)
TRACKS_BELOW = 0.5
#: Report sections after the paper's scenarios:
#: ``run(out, duration=, seed=, progress=, figures=) -> blocks``.
REPORT_SECTIONS = (run_beyond_paper,)
REACHED_L = 0.01  # m
REACHED_PSI = 0.05  # rad


@dataclass(frozen=True)
class FollowerClaims:
    """The paper's claims for one follower of one scenario, with our numbers."""

    follower: int
    rms_l: dict[str, float]  # controller -> second-half RMS of e_l
    rms_psi: dict[str, float]
    beats_l: bool | None  # R-A SMC below SMC (None when a run is missing)
    beats_psi: bool | None
    d_ratio: tuple[float, float] | None  # R-A SMC's RMS(d_hat - d)/RMS(d)
    reached: bool | None

    def to_json(self) -> dict:
        return {
            "follower": self.follower,
            "rms_l": self.rms_l,
            "rms_psi": self.rms_psi,
            "ra_smc_beats_smc_l": self.beats_l,
            "ra_smc_beats_smc_psi": self.beats_psi,
            "d_ratio": list(self.d_ratio) if self.d_ratio else None,
            "d_hat_tracks_d": [x < TRACKS_BELOW for x in self.d_ratio] if self.d_ratio else None,
            "formation_reached": self.reached,
        }


def follower_claims(metrics_rows: list[dict]) -> list[FollowerClaims]:
    """Evaluate the claims from the rows of :func:`runtime.results.metrics.metrics_table`."""
    by: dict[int, dict[str, dict]] = {}
    for row in metrics_rows:
        by.setdefault(int(row["follower"]), {})[row["controller"]] = row
    out = []
    for fid in sorted(by):
        rows = by[fid]
        ra, smc = rows.get("ra-smc"), rows.get("smc")
        beats_l: bool | None = None
        beats_psi: bool | None = None
        if ra is not None and smc is not None:
            beats_l = bool(ra["rms_l"] < smc["rms_l"])
            beats_psi = bool(ra["rms_psi"] < smc["rms_psi"])
        out.append(
            FollowerClaims(
                follower=fid,
                rms_l={c: r["rms_l"] for c, r in sorted(rows.items())},
                rms_psi={c: r["rms_psi"] for c, r in sorted(rows.items())},
                beats_l=beats_l,
                beats_psi=beats_psi,
                d_ratio=(ra["d_ratio_1"], ra["d_ratio_2"]) if ra else None,
                reached=bool(ra["peak_l"] < REACHED_L and ra["peak_psi"] < REACHED_PSI)
                if ra
                else None,
            )
        )
    return out


@dataclass
class ScenarioResult:
    """One scenario's runs, metrics and claims."""

    scenario: Scenario
    figures_of_paper: str
    runs: dict[str, Run]
    metrics: dict
    claims: list[FollowerClaims]
    out: Path


def run_scenario(
    name: str,
    figs: str,
    out: Path,
    *,
    duration: float | None,
    seed: int | None,
    progress: bool,
    animate: bool = False,
    figures: bool = True,
) -> ScenarioResult:
    """Simulate one paper scenario under every controller and write its results (with
    ``figures``, its PNG figures too)."""
    scenario = with_overrides(load_scenario(name), duration=duration, seed=seed)
    funcs = load_model(scenario.model).model_functions
    runs = {}
    for v in VARIANTS:
        runs[v] = simulate(scenario, v, funcs, progress=progress)
        if runs[v].interrupted:  # a partial run is no reproduction: Ctrl-C ends the command
            raise KeyboardInterrupt
    folder = out / scenario.name
    steps = Steps(scenario.name) if progress else None
    if steps:
        steps.step("logs, metrics and figures")
    try:
        metrics = write_results(runs, folder, animate=animate, figures_too=figures)
    finally:
        if steps:
            steps.close()
    return ScenarioResult(
        scenario, figs, runs, metrics, follower_claims(metrics["metrics"]), folder
    )

"""The report's section beyond the paper: the model-based variant ``ra-smc-ff``.

``ra-smc-ff`` feeds the nominal ``d_0 = L u_i + F`` of eq. (7)-(8) forward and leaves the
fuzzy compensator only ``d - d_0`` (docs/feedforward.md). The section sets it beside the
paper's R-A SMC and the sole SMC, follower by follower, with the second-half RMS of the
formation error ``e = [l - l^d, wrap(psi - psi^d)]`` and the compensation ratio
``RMS(d_hat - d) / RMS(d)`` (``runtime.results.metrics``; ``d_hat`` is the whole estimate of
``d`` in ``u``, so ``d_0`` included for ``ra-smc-ff``):

- at the paper's settings: the runs ``formation reproduce`` made of the four scenarios
  of §4 (every variant of ``runtime.control.sliding_mode.VARIANTS``);
- under degraded conditions (sensing noise, a delayed and lossy link that carries the
  leader's state and input, actuator limits): the scenario :data:`DEGRADED`, run here
  under the three controllers when it is shipped, its logs and metrics in
  ``<out>/<DEGRADED_DIR>/``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

from runtime.base.markup import Block, Heading, Paragraph, Table
from runtime.model.loader import load_model
from runtime.results.write import write_results
from runtime.scenario.spec import SCENARIO_DIR, Scenario, load_scenario
from runtime.sim.simulate import simulate, with_overrides

#: The controllers compared, in the table's order.
COMPARED: tuple[str, ...] = ("ra-smc", "ra-smc-ff", "smc")
#: The degraded scenario of the comparison (runtime/scenarios/<name>.toml).
DEGRADED = "line-circle-degraded"
#: Folder (in the output folder) of the degraded runs' logs, metrics and figures.
DEGRADED_DIR = "feedforward"


class _Result(Protocol):
    """What the section reads of a paper scenario's result (``runtime.report.reproduce``)."""

    scenario: Scenario
    metrics: dict


def _rows(name: str, metrics_rows: Sequence[dict]) -> list[tuple[str, ...]]:
    by: dict[int, dict[str, dict]] = {}
    for row in metrics_rows:
        if row["controller"] in COMPARED:
            by.setdefault(int(row["follower"]), {})[row["controller"]] = row
    out = []
    for fid in sorted(by):
        rows = by[fid]
        cells = [name, str(fid)]
        for key in ("rms_l", "rms_psi"):
            cells += [f"{rows[c][key]:.2e}" if c in rows else "-" for c in COMPARED]
        for c in COMPARED[:2]:
            r = rows.get(c)
            cells.append(f"{r['d_ratio_1']:.2f} / {r['d_ratio_2']:.2f}" if r else "-")
        out.append(tuple(cells))
    return out


def _factor(metrics_rows: Sequence[dict], key: str) -> tuple[float, int, int] | None:
    """Geometric mean of ``key``(ra-smc-ff) / ``key``(ra-smc) over the followers, and in how
    many of them ra-smc-ff is the lower."""
    by: dict[int, dict[str, float]] = {}
    for row in metrics_rows:
        by.setdefault(int(row["follower"]), {})[row["controller"]] = float(row[key])
    pairs = [
        (v["ra-smc-ff"], v["ra-smc"]) for v in by.values() if {"ra-smc", "ra-smc-ff"} <= set(v)
    ]
    pairs = [(a, b) for a, b in pairs if a > 0 and b > 0 and math.isfinite(a) and math.isfinite(b)]
    if not pairs:
        return None
    mean = math.exp(sum(math.log(a / b) for a, b in pairs) / len(pairs))
    return mean, sum(a < b for a, b in pairs), len(pairs)


def run_degraded(out: Path, like: Scenario | None) -> dict | None:
    """The three controllers on :data:`DEGRADED` (``None`` when it is not shipped), with the
    duration and seed of ``like`` (the paper scenario run with the same overrides); logs
    and metrics.json in ``out/DEGRADED_DIR/DEGRADED``."""
    if not (SCENARIO_DIR / f"{DEGRADED}.toml").is_file():
        return None
    scenario = load_scenario(DEGRADED)
    if like is not None:
        scenario = with_overrides(scenario, duration=like.duration, seed=like.delta.seed)
    funcs = load_model(scenario.model).model_functions
    runs = {v: simulate(scenario, v, funcs, progress=False) for v in COMPARED}
    return write_results(runs, out / DEGRADED_DIR / scenario.name, figures_too=False)


def feedforward_section(results: Sequence[_Result], out: Path) -> list[Block]:
    """The section: ra-smc-ff against ra-smc and smc at the paper's settings and on
    :data:`DEGRADED` (run here when shipped, else named as missing)."""
    blocks: list[Block] = [
        Heading("4. Beyond the paper: the model-based variant ra-smc-ff"),
        Paragraph(
            "ra-smc-ff feeds the nominal d_0 = L u_i + F of eq. (7)-(8) forward, computed by "
            "the generated model from the leader's state and input as the follower receives "
            "them, and leaves the fuzzy compensator d - d_0 = G Delta_k u_k + L Delta_i u_i + P "
            "(derivation and Lyapunov argument: docs/feedforward.md). Second-half RMS of the "
            "formation error; the d ratio is RMS(d_hat - d) / RMS(d) of the whole estimate of "
            "d in u (d_0 included for ra-smc-ff; 0 perfect, 1 no better than none)."
        ),
    ]
    header = (
        "scenario",
        "follower",
        *(f"RMS e_l {c}" for c in COMPARED),
        *(f"RMS e_psi {c}" for c in COMPARED),
        *(f"d ratio 1 / 2 {c}" for c in COMPARED[:2]),
    )
    rows: list[tuple[str, ...]] = []
    summary: list[tuple[str, ...]] = []
    stops: list[str] = []
    like = None
    for res in results:
        rows += _rows(res.scenario.name, res.metrics["metrics"])
        summary.append(_summary_row(res.scenario.name, res.metrics["metrics"]))
        stops += _stops(res.scenario.name, res.metrics)
        if res.scenario.name == DEGRADED.removesuffix("-degraded"):
            like = res.scenario
    degraded = run_degraded(out, like)
    if degraded is not None:
        rows += _rows(DEGRADED, degraded["metrics"])
        summary.append(_summary_row(DEGRADED, degraded["metrics"]))
        stops += _stops(DEGRADED, degraded)
    blocks.append(Heading("At the paper's settings and degraded", 3))
    blocks += [Paragraph(s) for s in stops]
    blocks.append(Table(header, tuple(rows)))
    blocks.append(
        Table(
            (
                "scenario",
                "RMS e_l ra-smc-ff / ra-smc (geometric mean; followers where lower)",
                "RMS e_psi ...",
                "d ratio 1 ...",
            ),
            tuple(summary),
        )
    )
    if degraded is None:
        blocks.append(
            Paragraph(
                f"The degraded scenario {DEGRADED} (runtime/scenarios/{DEGRADED}.toml: sensing "
                "noise, communication delay and loss, actuator limits) is not in this build: "
                "its rows are left out."
            )
        )
    return blocks


def _stops(name: str, metrics: dict) -> list[str]:
    """One line per compared run of ``metrics`` (``runtime.results.write.scenario_metrics``)
    that stopped early."""
    out = []
    for c in COMPARED:
        stop = metrics.get("runs", {}).get(c, {}).get("stop")
        if stop:
            out.append(
                f"**{name}, {c} stopped at t = {stop['time']:.3f} s: {stop['reason']}** "
                "(its metrics cover the logged part)."
            )
    return out


def _summary_row(name: str, metrics_rows: Sequence[dict]) -> tuple[str, ...]:
    cells = [name]
    for key in ("rms_l", "rms_psi", "d_ratio_1"):
        f = _factor(metrics_rows, key)
        cells.append(f"{f[0]:.2f}x ({f[1]} of {f[2]})" if f else "-")
    return tuple(cells)

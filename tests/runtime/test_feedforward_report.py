"""The report's ra-smc-ff section (runtime/report/feedforward.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from runtime.base.markup import Paragraph, Table
from runtime.report import feedforward as fr
from runtime.scenario.spec import Scenario, load_scenario
from runtime.sim.simulate import with_overrides


@dataclass
class _Res:
    scenario: Scenario
    metrics: dict


def _row(controller: str, follower: int, rms_l: float, rms_psi: float, r1: float) -> dict:
    return {
        "controller": controller,
        "follower": follower,
        "rms_l": rms_l,
        "rms_psi": rms_psi,
        "d_ratio_1": r1,
        "d_ratio_2": 0.5,
    }


def test_table_and_factors_from_the_metrics(monkeypatch, tmp_path):
    monkeypatch.setattr(fr, "DEGRADED", "no-such-scenario")
    rows = [
        _row("ra-smc", 2, 1e-4, 2e-3, 0.9),
        _row("ra-smc-ff", 2, 4e-4, 1e-3, 1.8),
        _row("smc", 2, 1e-3, 1e-2, 1.0),
        _row("ra-smc-sat", 2, 5e-5, 5e-3, 0.8),  # not compared
        _row("ra-smc", 3, 2e-4, 1e-3, 1.0),
        _row("ra-smc-ff", 3, 2e-4, 4e-3, 0.5),
    ]
    sc = load_scenario("line-circle")
    stop = {"reason": "follower 3: l <= r", "time": 2.18, "follower": 3}
    runs = {"ra-smc": {"stop": None}, "ra-smc-ff": {"stop": stop}, "ra-smc-sat": {"stop": stop}}
    blocks = fr.feedforward_section([_Res(sc, {"metrics": rows, "runs": runs})], tmp_path)
    notes = [b.text for b in blocks if isinstance(b, Paragraph) and "stopped" in b.text]
    assert notes == [
        "**line-circle, ra-smc-ff stopped at t = 2.180 s: follower 3: l <= r** "
        "(its metrics cover the logged part)."
    ]
    tables = [b for b in blocks if isinstance(b, Table)]
    detail, summary = tables
    assert [r[:2] for r in detail.rows] == [("line-circle", "2"), ("line-circle", "3")]
    assert detail.rows[0][2:5] == ("1.00e-04", "4.00e-04", "1.00e-03")
    assert detail.rows[1][4] == "-"  # follower 3 has no smc row
    # l: ratios 4 and 1 -> geometric mean 2, lower in none; psi: 0.5 and 4 -> sqrt 2, 1 of 2
    assert summary.rows[0] == (
        "line-circle",
        "2.00x (0 of 2)",
        f"{math.sqrt(2):.2f}x (1 of 2)",
        f"{math.sqrt(2 * 0.5):.2f}x (1 of 2)",
    )
    assert any(isinstance(b, Paragraph) and "no-such-scenario" in b.text for b in blocks)


def test_the_degraded_scenario_is_run_when_shipped(monkeypatch, tmp_path):
    """A shipped scenario under DEGRADED is run under the three controllers with the
    paper run's duration, written out, and gets its rows."""
    monkeypatch.setattr(fr, "DEGRADED", "line-sine")
    like = with_overrides(load_scenario("line-circle"), duration=0.05)
    metrics = fr.run_degraded(tmp_path, like)
    assert metrics is not None
    assert {r["controller"] for r in metrics["metrics"]} == set(fr.COMPARED)
    folder = tmp_path / fr.DEGRADED_DIR / "line-sine"
    assert (folder / "metrics.json").is_file()
    assert {p.name for p in folder.glob("log-*.npz")} == {f"log-{c}.npz" for c in fr.COMPARED}

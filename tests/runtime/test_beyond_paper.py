"""The section "beyond the paper" of formation reproduce: its runs, files and table."""

from __future__ import annotations

import json

from runtime.base.markup import Heading, Table
from runtime.report.beyond_paper import CASES, FOLDER, run_beyond_paper
from runtime.report.reproduce import REPORT_SECTIONS


def test_beyond_the_paper_runs_both_cases_and_reports_their_metrics(tmp_path):
    assert run_beyond_paper in REPORT_SECTIONS
    blocks = run_beyond_paper(tmp_path, duration=0.2, seed=None, progress=False, figures=False)
    assert isinstance(blocks[0], Heading) and blocks[0].text.startswith("5. Beyond the paper")
    tables = [b for b in blocks if isinstance(b, Table)]
    assert len(tables) == len(CASES) == 2
    for case, table in zip(CASES, tables, strict=True):
        folder = tmp_path / FOLDER / case.name
        metrics = json.loads((folder / "metrics.json").read_text())
        assert sorted(metrics["runs"]) == ["ra-smc", "smc"]
        assert all(r["completed"] for r in metrics["runs"].values())
        rows = {(m["follower"], m["controller"]): m for m in metrics["metrics"]}
        for row in table.rows:
            fid = int(row[0])
            assert row[1] == f"{rows[(fid, 'ra-smc')]['rms_l']:.2e}"
            assert row[2] == f"{rows[(fid, 'smc')]['rms_l']:.2e}"
            assert row[5] == f"{rows[(fid, 'smc')]['rms_psi']:.2e}"
        assert (folder / "log-ra-smc.npz").is_file()
    ll = json.loads((tmp_path / FOLDER / "ll-triangle" / "metrics.json").read_text())
    assert ll["scenario"] == "ll-triangle"
    assert not list((tmp_path / FOLDER).glob("*/*.png"))

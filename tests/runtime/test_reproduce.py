"""``formation reproduce`` end to end on a short horizon: its files, its claims, its audit.

Every claim of summary.json is checked against the logs the command wrote: the
second-half RMS of ``e_l = l - l^d`` and ``e_psi = wrap(psi - psi^d)`` is recomputed
here from each ``log-*.npz`` with the trapezoidal rule written out by hand.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from runtime.cli import main
from runtime.report.beyond_paper import SHOWN

SCENARIOS = ("line-circle", "triangle-circle", "line-sine", "pentagon-line")
CONTROLLERS = ("ra-smc", "ra-smc-sat", "smc")
TERMS = ("G", "L", "F1", "F2", "P1", "P2")
CLAIM_KEYS = {
    "follower",
    "rms_l",
    "rms_psi",
    "ra_smc_beats_smc_l",
    "ra_smc_beats_smc_psi",
    "d_ratio",
    "d_hat_tracks_d",
    "formation_reached",
}
DURATION = 0.2
# the module's fixture reproduces the paper's four scenarios and the section beyond the paper
# with their 28 figures: over the global limit on a loaded machine
pytestmark = pytest.mark.timeout(900)


def _second_half_rms(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """sqrt(int y^2 dt / span) over t >= (t_0 + t_end) / 2, trapezoids summed by hand."""
    keep = t >= t[0] + 0.5 * (t[-1] - t[0])
    t, y2 = t[keep], y[keep] ** 2
    area = (0.5 * (y2[1:] + y2[:-1]) * np.diff(t)[:, None]).sum(axis=0)
    return np.sqrt(area / (t[-1] - t[0]))


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "tmp"
    return main(["reproduce", "--duration", str(DURATION), "--out", str(out)]), out


def test_exit_code_and_files(reproduced):
    rc, out = reproduced
    assert rc == 0
    for name in ("summary.json", "report.md", "report.html"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["report"] == [str(out / "report.md"), str(out / "report.html")]
    md = (out / "report.md").read_text()
    assert "<html" in (out / "report.html").read_text().lower()
    for name in SCENARIOS:
        folder = out / name
        assert (folder / "metrics.json").is_file(), name
        for c in CONTROLLERS:
            assert (folder / f"log-{c}.npz").is_file(), (name, c)
        assert name in md
    assert "## 5. Beyond the paper" in md
    for case, scenario in (
        ("ll-triangle", "ll-triangle"),
        ("line-circle-kinematic", "line-circle"),
    ):
        folder = out / "beyond-the-paper" / case
        assert (folder / "metrics.json").is_file()
        assert f"beyond-the-paper/{case}/" in md  # its figures, the ones it shows
        shown = {f"{scenario}_{key}.png" for key, _ in SHOWN}
        assert {p.name for p in folder.glob("*.png")} == shown
        assert all(f"beyond-the-paper/{case}/{name}" in md for name in shown)
    assert len(list(out.glob("*/*.png"))) == 6 * len(SCENARIOS)


def test_audit_section(reproduced):
    _, out = reproduced
    audit = json.loads((out / "summary.json").read_text())["audit"]
    assert audit["residual_zero"] is True
    assert audit["terms"] == dict.fromkeys(TERMS, "holds")


def test_claims_match_the_logs(reproduced):
    _, out = reproduced
    scenarios = json.loads((out / "summary.json").read_text())["scenarios"]
    assert sorted(scenarios) == sorted(SCENARIOS)
    for name, entry in scenarios.items():
        assert entry["completed"] is True
        logs = {c: np.load(out / name / f"log-{c}.npz") for c in CONTROLLERS}
        for log in logs.values():
            assert log["t"].size == round(DURATION / 1e-3)
        followers = logs["smc"]["follower_ids"].tolist()
        claims = entry["claims"]
        assert [c["follower"] for c in claims] == followers
        for f, claim in enumerate(claims):
            assert set(claim) == CLAIM_KEYS
            for c, log in logs.items():
                e_l = log["l"] - log["desired"][:, 0]
                d_psi = log["psi"] - log["desired"][:, 1]
                e_psi = np.arctan2(np.sin(d_psi), np.cos(d_psi))
                t = log["t"]
                assert claim["rms_l"][c] == pytest.approx(_second_half_rms(t, e_l)[f], rel=1e-9)
                assert claim["rms_psi"][c] == pytest.approx(_second_half_rms(t, e_psi)[f], rel=1e-9)
            rl, rp = claim["rms_l"], claim["rms_psi"]
            assert claim["ra_smc_beats_smc_l"] is (rl["ra-smc"] < rl["smc"])
            assert claim["ra_smc_beats_smc_psi"] is (rp["ra-smc"] < rp["smc"])
            assert len(claim["d_ratio"]) == 2 and all(math.isfinite(x) for x in claim["d_ratio"])
            assert claim["d_hat_tracks_d"] == [x < 0.5 for x in claim["d_ratio"]]
            assert isinstance(claim["formation_reached"], bool)

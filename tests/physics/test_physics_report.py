"""``formation reproduce --physics``'s section: the paper's scenarios on MuJoCo beside
eq. (3), the claim per follower, the stops with their reasons.

The default run checks the section on 0.3 s of line-circle without figures (the runs,
the table, the MJCF and logs written); the figures' rendering (matplotlib, most of the
time) is the slow variant."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("mujoco")

from runtime.base.markup import Block, Heading, Image, Paragraph, Table  # noqa: E402
from runtime.report.physics import CONTROLLERS, physics_section  # noqa: E402
from runtime.report.reproduce import ScenarioResult, run_scenario  # noqa: E402
from runtime.scenario.spec import load_scenario  # noqa: E402
from runtime.sim.simulate import simulate, with_overrides  # noqa: E402

DURATION = 0.3


def _eq3_result(out: Path) -> ScenarioResult:
    """line-circle's eq. (3) runs of the reproduction, without writing their results."""
    scenario = with_overrides(load_scenario("line-circle"), duration=DURATION, seed=None)
    runs = {v: simulate(scenario, v, progress=False) for v in CONTROLLERS}
    return ScenarioResult(scenario, "Fig. 5-9", runs, {}, [], out / scenario.name)


def _check_section(blocks: list[Block], out: Path) -> None:
    assert isinstance(blocks[0], Heading)
    tables = [b for b in blocks if isinstance(b, Table)]
    assert len(tables) == 1 and len(tables[0].rows) == 2  # followers 2 and 3
    for row in tables[0].rows:
        eq3, mujoco = float(row[1]), float(row[2])
        assert eq3 > 0 and mujoco > 0 and eq3 != mujoco
        assert row[-1] in ("holds", "does not hold") or row[-1].startswith("not assessed")
    folder = out / "physics" / "line-circle"
    assert (folder / "line-circle-mujoco.xml").is_file()
    assert (folder / "log-ra-smc.npz").is_file() and (folder / "log-smc.npz").is_file()
    assert any(isinstance(b, Paragraph) and "friction" in b.text for b in blocks)


@pytest.mark.timeout(120)
def test_the_section_sets_mujoco_beside_eq3(tmp_path: Path) -> None:
    blocks = physics_section([_eq3_result(tmp_path)], tmp_path, progress=False, figures=False)
    _check_section(blocks, tmp_path)
    assert not any(isinstance(b, Image) for b in blocks)
    assert not list((tmp_path / "physics" / "line-circle").glob("*.png"))


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_the_section_with_figures_from_the_reproduction(tmp_path: Path) -> None:
    result = run_scenario(
        "line-circle", "Fig. 5-9", tmp_path, duration=DURATION, seed=None, progress=False
    )
    blocks = physics_section([result], tmp_path, progress=False)
    _check_section(blocks, tmp_path)
    assert any(isinstance(b, Image) for b in blocks)

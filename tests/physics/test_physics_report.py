"""``formation reproduce --physics``'s section: the paper's scenarios on MuJoCo beside
eq. (3), the claim per follower, the stops with their reasons."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("mujoco")

from runtime.base.markup import Heading, Paragraph, Table  # noqa: E402
from runtime.report.physics import physics_section  # noqa: E402
from runtime.report.reproduce import run_scenario  # noqa: E402


@pytest.mark.timeout(300)
def test_the_section_sets_mujoco_beside_eq3(tmp_path: Path) -> None:
    result = run_scenario(
        "line-circle", "Fig. 5-9", tmp_path, duration=0.3, seed=None, progress=False
    )
    blocks = physics_section([result], tmp_path, progress=False)
    assert isinstance(blocks[0], Heading)
    tables = [b for b in blocks if isinstance(b, Table)]
    assert len(tables) == 1 and len(tables[0].rows) == 2  # followers 2 and 3
    for row in tables[0].rows:
        eq3, mujoco = float(row[1]), float(row[2])
        assert eq3 > 0 and mujoco > 0 and eq3 != mujoco
        assert row[-1] in ("holds", "does not hold") or row[-1].startswith("not assessed")
    folder = tmp_path / "physics" / "line-circle"
    assert (folder / "line-circle-mujoco.xml").is_file()
    assert (folder / "log-ra-smc.npz").is_file() and (folder / "log-smc.npz").is_file()
    assert any(isinstance(b, Paragraph) and "friction" in b.text for b in blocks)

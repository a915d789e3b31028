"""A campaign on MuJoCo: 20 draws of Delta (eq. 30) on a Dask LocalCluster, rows in the
campaign's Parquet schema with the plant as a column."""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq
import pytest

pytest.importorskip("mujoco")

from runtime.base.errors import InputFileError  # noqa: E402
from runtime.campaign.cluster import connect  # noqa: E402
from runtime.campaign.execute import run_campaign  # noqa: E402
from runtime.campaign.spec import load_campaign  # noqa: E402
from runtime.campaign.store import table_of  # noqa: E402
from runtime.campaign.worker import Task, run_draw  # noqa: E402
from runtime.scenario.spec import scenario_path  # noqa: E402

CAMPAIGN = """
scenario = "{scenario}"
controllers = ["ra-smc"]
draws = 20
seed = 3
duration = 0.3
backend = "c"
plant = "mujoco"

[vary]
"delta" = {{ low = -0.15, high = 0.15 }}
"""


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_delta_campaign_runs_on_mujoco(tmp_path: Path) -> None:
    spec = tmp_path / "physics.toml"
    spec.write_text(CAMPAIGN.format(scenario="line-circle"))
    out = tmp_path / "out"
    with connect(workers=2) as client:
        client.wait_for_workers(2, timeout=120)
        summary = run_campaign(load_campaign(spec), out, client=client, progress=False)
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert len(rows) == 20 == summary["runs"]
    assert {r["plant"] for r in rows} == {"mujoco"}
    assert all(r["error"] is None for r in rows)
    assert all(r["simulated_time"] > 0.2 for r in rows)
    eps = {r["delta.r2.eps"] for r in rows}
    assert len(eps) == 20 and all(abs(e) <= 0.15 for e in eps)
    # the same schema as a campaign on eq. (3): the columns of the model plant's rows
    assert {"run_key", "backend", "completed", "rms_l", "delta.max_abs"} <= set(rows[0])


def test_mujoco_campaign_refuses_the_pil_backend(tmp_path: Path) -> None:
    spec = tmp_path / "pil.toml"
    spec.write_text(CAMPAIGN.format(scenario="line-circle").replace('"c"', '"pil"'))
    with pytest.raises(InputFileError, match="plant"):
        load_campaign(spec)


def test_a_draw_on_mujoco_is_a_row_with_its_plant() -> None:
    """The worker's side of the campaign above (in the default run; the Dask campaign is
    behind the slow marker)."""
    text = scenario_path("line-circle").read_text().replace("duration = 20.0", "duration = 0.05")
    for backend in ("python", "c"):
        task = Task(0, 0, 5, text, "g0-d0.toml", backend, (("ra-smc", "k"),), "mujoco")
        rows = run_draw(task)
        assert len(rows) == 1 and rows[0]["error"] is None and rows[0]["completed"]
        assert rows[0]["plant"] == "mujoco" and rows[0]["backend"] == backend
        assert str(table_of(rows).schema.field("plant").type) == "string"

"""``formation campaign`` throughput: runs per second per core, 1 -> 2 worker scaling, a
10^4-run campaign and the per-run cost that Dask adds.

Each number is the wall time of the whole :func:`runtime.campaign.execute.run_campaign`
call: the local cluster's start, planning, scheduling, the runs, the Parquet batches,
runs.parquet, summary.json and report.html.

1. ``line-circle``, ra-smc, 20 s, C backend, :data:`DRAWS` draws on 1 worker and on 2
   workers: runs/s per core (1 worker), and the scaling ``t(1 worker) / t(2 workers)``.
   Targets of the issue: >= 15 runs/s per core, >= 1.8x.
2. A campaign of :data:`BIG` runs on 2 workers (``line-circle``, ra-smc, :data:`BIG_DURATION`
   s): its wall time, and the per-run overhead ``(wall - sum(run wall times) / workers) /
   runs``, i.e. what the campaign machinery (Dask, Parquet, summary) adds to each run.

The draws vary each follower's initial pose (``initial_pose_jitter``); ``Delta`` is drawn
per run when the C backend takes it at run time (:data:`DELTA_AT_RUN_TIME`), else fixed
(a library per ``Delta`` would time the compiler, not the campaign). The C library is
built once before the timed runs. ``BENCH_CAMPAIGN_DRAWS``, ``BENCH_CAMPAIGN_BIG`` and
``BENCH_CAMPAIGN_BIG_DURATION`` override :data:`DRAWS`, :data:`BIG`, :data:`BIG_DURATION`.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

from runtime.campaign.execute import run_campaign
from runtime.campaign.spec import load_campaign
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate

DRAWS = int(os.environ.get("BENCH_CAMPAIGN_DRAWS", "1000"))
BIG = int(os.environ.get("BENCH_CAMPAIGN_BIG", "10000"))
BIG_DURATION = float(os.environ.get("BENCH_CAMPAIGN_BIG_DURATION", "20.0"))
#: True once the C backend takes Delta at run time (one library serves every draw).
DELTA_AT_RUN_TIME = True


def _text(draws: int, duration: float) -> str:
    fixed = "" if DELTA_AT_RUN_TIME else (
        '"leader.delta" = [0.1, -0.05]\n'
        '"followers[0].delta" = [-0.12, 0.08]\n'
        '"followers[1].delta" = [0.05, 0.11]\n'
    )  # fmt: skip
    return f"""
scenario = "line-circle"
controllers = ["ra-smc"]
draws = {draws}
seed = 3
duration = {duration}
backend = "c"

[set]
{fixed}
[vary]
"initial_pose_jitter" = {{ position = 0.02, angle = 0.05 }}
"""


def _run(folder: Path, draws: int, duration: float, workers: int) -> tuple[float, dict]:
    path = folder / f"bench-{draws}-{workers}.toml"
    path.write_text(_text(draws, duration))
    campaign = load_campaign(path)
    start = time.perf_counter()
    summary = run_campaign(campaign, folder / f"out-{draws}-{workers}", workers=workers,
                           progress=False)  # fmt: skip
    return time.perf_counter() - start, summary


def _warm() -> None:
    """Build the C library of the benchmark's scenario once (not timed)."""
    simulate(load_scenario("line-circle"), "ra-smc", progress=False, backend="c")


def main() -> dict:
    _warm()
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t1, s1 = _run(folder, DRAWS, 20.0, 1)
        t2, s2 = _run(folder, DRAWS, 20.0, 2)
        out["line_circle_20s"] = {
            "runs": s1["runs"],
            "one_worker_s": t1,
            "two_workers_s": t2,
            "runs_per_s_per_core": s1["runs"] / t1,
            "runs_per_s_two_workers": s2["runs"] / t2,
            "scaling_1_to_2": t1 / t2,
        }
        tb, sb = _run(folder, BIG, BIG_DURATION, 2)

        walls = pq.read_table(folder / f"out-{BIG}-2" / "runs.parquet", columns=["wall_time"])
        busy = sum(walls.column("wall_time").to_pylist())
        out["big"] = {
            "runs": sb["runs"],
            "duration_s": BIG_DURATION,
            "wall_s": tb,
            "runs_per_s": sb["runs"] / tb,
            "sum_of_run_wall_times_s": busy,
            "overhead_per_run_ms": 1e3 * (tb - busy / sb["workers"]) / sb["runs"],
            "errors": sb["errors"],
        }
    out["targets"] = {
        "runs_per_s_per_core_ge_15": {
            "value": out["line_circle_20s"]["runs_per_s_per_core"],
            "met": out["line_circle_20s"]["runs_per_s_per_core"] >= 15,
        },
        "scaling_ge_1_8": {
            "value": out["line_circle_20s"]["scaling_1_to_2"],
            "met": out["line_circle_20s"]["scaling_1_to_2"] >= 1.8,
        },
        "big_campaign_completes": {"value": out["big"]["runs"], "met": out["big"]["errors"] == 0},
    }
    out["delta_at_run_time"] = DELTA_AT_RUN_TIME
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(main(), indent=2))

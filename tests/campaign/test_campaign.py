"""formation campaign on a real Dask LocalCluster: rows, determinism over workers, resume
after a kill, failed runs as rows, a dead worker, one-line errors, 127.0.0.1 only.

The campaigns are small (2 grid points x 2 draws x 2 controllers, 2 s, Python backend)
so a cluster's start dominates; one module-scoped 2-worker cluster serves most tests.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cloudpickle
import psutil
import pyarrow.parquet as pq
import pytest

from runtime.base.errors import FormationError
from runtime.campaign import execute as ex
from runtime.campaign.cluster import LOCALHOST, START_SECONDS, connect
from runtime.campaign.execute import run_campaign
from runtime.campaign.plan import draws
from runtime.campaign.spec import load_campaign
from runtime.campaign.store import journal_dir
from runtime.campaign.worker import Task
from runtime.cli import main
from runtime.results.metrics import follower_metrics
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate

SMALL = """
scenario = "line-circle"
controllers = ["ra-smc", "smc"]
draws = 2
seed = 7
duration = 2.0
backend = "python"

[vary]
"delta" = { low = -0.3, high = 0.3 }
"disturbance.follower.amplitude" = { low = 0.1, high = 0.4 }
"initial_pose_jitter" = { position = 0.05, angle = 0.2 }

[grid]
"leader.v" = [0.4, 0.5]
"""
#: a grid point whose runs raise: 10^5 plant steps per controller period (check_resources)
FAILING = SMALL.replace('"leader.v" = [0.4, 0.5]', '"dt" = [1e-3, 1e-8]')
#: columns that depend on the machine, not on the draw
TIMING = {"wall_time"}


def _campaign(tmp_path: Path, text: str, name: str = "small"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return load_campaign(path)


def _rows(out: Path) -> list[dict]:
    return pq.read_table(out / "runs.parquet").to_pylist()


def _listening(proc: psutil.Process) -> list[tuple[int, str, int]]:
    found = []
    for p in [proc, *proc.children(recursive=True)]:
        try:
            for c in p.net_connections(kind="inet"):
                if c.status == psutil.CONN_LISTEN:
                    found.append((p.pid, c.laddr.ip, c.laddr.port))
        except psutil.NoSuchProcess:
            continue
    return found


@pytest.fixture(scope="module")
def client():
    with connect(workers=2) as c:  # returns once both workers have joined
        yield c


@pytest.fixture(scope="module")
def two_workers(client, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("two")
    out = tmp / "out"
    summary = run_campaign(_campaign(tmp, SMALL), out, client=client, progress=False)
    return summary, out


def test_every_server_listens_on_localhost_only(client):
    """Scheduler, nannies, workers and every dashboard of the local cluster: 127.0.0.1."""
    sockets = _listening(psutil.Process())
    info = client.scheduler_info(n_workers=-1)
    assert info["address"].startswith(f"tcp://{LOCALHOST}:")
    assert len(info["workers"]) == 2
    for address, w in info["workers"].items():
        assert address.startswith(f"tcp://{LOCALHOST}:") and w["host"] == LOCALHOST
        assert w["nanny"].startswith(f"tcp://{LOCALHOST}:")
    assert client.dashboard_link.startswith(f"http://{LOCALHOST}:")
    # scheduler + its dashboard + 2 nannies in this process, worker + dashboard per worker
    assert len(sockets) >= 8
    assert {ip for _, ip, _ in sockets} == {LOCALHOST}


def test_one_row_per_run(two_workers):
    summary, out = two_workers
    rows = _rows(out)
    assert len(rows) == 2 * 2 * 2 == summary["runs"] == summary["computed"]
    assert {(r["point"], r["draw"], r["controller"]) for r in rows} == {
        (g, d, c) for g in (0, 1) for d in (0, 1) for c in ("ra-smc", "smc")
    }
    for r in rows:
        assert r["error"] is None and r["completed"]
        assert r["leader.v"] == (0.4, 0.5)[r["point"]]
        assert 0.1 <= r["disturbance.follower.amplitude"] <= 0.4
        assert abs(r["initial_pose_jitter.f2.x"]) <= 0.05
        assert r["delta.max_abs"] <= 0.3
        assert r["rms_l"] == max(r["rms_l.f2"], r["rms_l.f3"])
    # paired draws: both controllers of a draw saw the same seed, Delta and values
    by = {(r["point"], r["draw"], r["controller"]): r for r in rows}
    for g in (0, 1):
        for d in (0, 1):
            a, b = by[g, d, "ra-smc"], by[g, d, "smc"]
            for k in ("seed", "delta.r2.eps", "disturbance.follower.amplitude"):
                assert a[k] == b[k]
    assert (out / "report.html").read_text().count("<svg") >= 3
    assert summary["points"][1]["paired"][0]["draws"] == 2


def test_a_worst_draw_re_runs_as_its_row(two_workers):
    """The scenario file written for a worst draw gives the row's numbers again."""
    _, out = two_workers
    files = sorted((out / "worst").glob("g*-d*.toml"))
    assert files
    g, d = (int(x[1:]) for x in files[0].stem.split("-"))
    row = next(r for r in _rows(out) if (r["point"], r["draw"], r["controller"]) == (g, d, "smc"))
    run = simulate(load_scenario(files[0]), "smc", progress=False, backend="python")
    assert run.log.delta.tolist() == [
        [row[f"delta.r{n}.eps"], row[f"delta.r{n}.eps_prime"]] for n in (1, 2, 3)
    ]
    assert follower_metrics(run.log)["rms_l"].max() == row["rms_l"]


def test_one_worker_gives_the_same_rows(two_workers, tmp_path):
    _, out2 = two_workers
    out1 = tmp_path / "out"
    run_campaign(_campaign(tmp_path, SMALL), out1, workers=1, progress=False)
    one, two = _rows(out1), _rows(out2)
    assert [{k: v for k, v in r.items() if k not in TIMING} for r in one] == [
        {k: v for k, v in r.items() if k not in TIMING} for r in two
    ]


def test_a_raising_run_is_a_failed_row(client, tmp_path):
    out = tmp_path / "out"
    summary = run_campaign(_campaign(tmp_path, FAILING), out, client=client, progress=False)
    rows = _rows(out)
    assert len(rows) == 8
    bad = [r for r in rows if r["point"] == 1]
    assert len(bad) == 4 and summary["errors"] == 4
    for r in bad:
        assert "FormationError" in r["error"] and "plant steps per controller period" in r["error"]
        assert not r["completed"] and not r["success"] and r["rms_l"] is None
    assert all(r["error"] is None for r in rows if r["point"] == 0)
    # no run of point 1 completed: its quantiles are null with a reason, never NaN
    text = (out / "summary.json").read_text()
    doc = json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in summary.json"))
    reasons = doc["non_finite"]["values"]
    assert reasons and set(reasons.values()) == {"nan"}
    assert all(key.startswith("points[1].") for key in reasons), reasons
    assert summary["non_finite"] == doc["non_finite"]


def _dies_on_draw_one(task: Task) -> list[dict]:
    if task.draw == 1:
        os._exit(3)
    from runtime.campaign.worker import run_draw

    return run_draw(task)


def _run_dying_on_draw_one(client, tmp_path: Path) -> tuple[list[dict], dict]:
    """The rows and summary of the small campaign (0.1 s runs) whose draw 1 kills its
    worker (:func:`_dies_on_draw_one`, shipped to the workers by value: ``os._exit`` in
    the task, the same draws every time). It starts and ends with both workers up: each
    death's nanny starts a new worker, waited for with a deadline."""
    client.wait_for_workers(2, timeout=START_SECONDS)
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        campaign = _campaign(tmp_path, SMALL.replace("duration = 2.0", "duration = 0.1"))
        out = tmp_path / "out"
        summary = run_campaign(campaign, out, client=client, progress=False, run=_dies_on_draw_one)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    client.wait_for_workers(2, timeout=START_SECONDS)
    return _rows(out), summary


def test_the_local_workers_run_without_dask_s_malloc_trim_setting(client):
    """LOCAL_CONFIG: one BLAS thread per worker, glibc's adaptive mmap threshold left on,
    no statistical profiler."""
    names = ("MALLOC_TRIM_THRESHOLD_", "OPENBLAS_NUM_THREADS")
    envs = client.run(lambda: {k: os.environ.get(k) for k in names})
    assert len(envs) == 2
    for env in envs.values():
        assert env == {"MALLOC_TRIM_THRESHOLD_": None, "OPENBLAS_NUM_THREADS": "1"}
    import dask
    from dask.utils import parse_timedelta

    assert client.run(lambda: dask.config.get("distributed.worker.profile.enabled")) == {
        w: False for w in envs
    }
    # while the cluster lives, it never closes a nanny that is starting its worker again
    assert parse_timedelta(dask.config.get("distributed.deploy.lost-worker-timeout")) > 1e8


@pytest.mark.timeout(2 * START_SECONDS)
def test_a_chunk_whose_worker_dies_is_run_again_draw_by_draw(client, tmp_path, monkeypatch):
    """Several draws per Dask task: the chunk holding draw 1 loses its worker, its draws
    run again one per task, and only draw 1's rows are failed (12 worker deaths)."""
    monkeypatch.setattr(ex, "TASKS_PER_WORKER", 1)  # 4 draws, 2 workers: chunks of 2
    assert [len(c) for c in ex.chunks(list(range(4)), 2)] == [2, 2]  # type: ignore[arg-type]
    rows, summary = _run_dying_on_draw_one(client, tmp_path)
    assert len(rows) == 8 and summary["errors"] == 4
    assert {(r["point"], r["draw"]) for r in rows if r["error"]} == {(0, 1), (1, 1)}
    assert all(r["completed"] for r in rows if not r["error"])


@pytest.mark.timeout(2 * START_SECONDS)
def test_a_dead_worker_is_failed_rows(client, tmp_path):
    rows, summary = _run_dying_on_draw_one(client, tmp_path)
    assert len(rows) == 8 and summary["errors"] == 4
    for r in rows:
        if r["draw"] == 1:
            assert "worker" in r["error"].lower() and not r["completed"]
        else:
            assert r["error"] is None and r["completed"]


def test_a_cluster_left_without_workers_is_failed_rows_not_a_hang(tmp_path, monkeypatch):
    """Every worker gone and none started again (its nanny closed): the draws waiting
    become failed rows that say so once :data:`NO_WORKER_SECONDS` have passed."""
    monkeypatch.setattr(ex, "NO_WORKER_SECONDS", 2.0)
    with connect(workers=1) as lonely:
        lonely.retire_workers(close_workers=True)  # the worker and its nanny close
        deadline = time.monotonic() + START_SECONDS
        while lonely.scheduler_info(n_workers=-1)["workers"] and time.monotonic() < deadline:
            time.sleep(0.05)
        start = time.monotonic()
        summary = run_campaign(
            _campaign(tmp_path, SMALL), tmp_path / "out", client=lonely, progress=False
        )
        waited = time.monotonic() - start
    rows = _rows(tmp_path / "out")
    assert len(rows) == 8 and summary["errors"] == 8
    assert {r["error"] for r in rows} == {
        "the Dask cluster has had no worker for 2 s (its workers died and none was started "
        "again); --retry-failed runs this draw again"
    }
    assert 2.0 <= waited < 60


def test_resuming_with_another_backend_is_refused_and_keeps_the_rows(client, tmp_path):
    """Rows of the python backend, resumed with --backend c: refused in one line, not
    reused under the other backend's name."""
    import dataclasses

    campaign = _campaign(tmp_path, SMALL.replace("duration = 2.0", "duration = 0.1"))
    out = tmp_path / "out"
    run_campaign(campaign, out, client=client, progress=False)
    before = _rows(out)
    with pytest.raises(FormationError) as err:
        run_campaign(dataclasses.replace(campaign, backend="c"), out, client=client, progress=False)
    text = str(err.value)
    assert "\n" not in text
    assert "8 with --backend python" in text and "asks for --backend c" in text
    assert "resume with --backend python" in text
    assert _rows(out) == before


def test_two_runs_with_one_run_key_are_refused_before_running(client, tmp_path, monkeypatch):
    """A plan whose draws 0 and 1 have one scenario text would be one row for two runs:
    the campaign stops before running anything and writes nothing."""
    import dataclasses

    def twinned(campaign):
        plan = list(draws(campaign))
        twin = dataclasses.replace(plan[1], scenario_text=plan[0].scenario_text)
        return [plan[0], twin, *plan[2:]]

    monkeypatch.setattr(ex, "draws", twinned)
    out = tmp_path / "out"
    with pytest.raises(FormationError, match="draws g0-d0 and g0-d1 are the same run"):
        run_campaign(_campaign(tmp_path, SMALL), out, client=client, progress=False)
    assert not out.exists() and not journal_dir(out).exists()


def test_resume_after_a_kill_runs_only_the_missing_rows(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    out = tmp_path / "out"
    journal = journal_dir(out)
    cmd = [sys.executable, "-m", "runtime.cli", "campaign", str(path), "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "1", "--batch", "1"],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while len(list(journal.glob("batch-*.parquet"))) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, "the campaign ended before it was killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    flushed = sum(pq.read_table(p).num_rows for p in journal.glob("batch-*.parquet"))
    assert 2 <= flushed < 8
    assert not out.exists()
    campaign = load_campaign(path)
    summary = run_campaign(campaign, out, workers=1, progress=False)
    assert (summary["reused"], summary["computed"]) == (flushed, 8 - flushed)
    assert not journal.exists() and len(_rows(out)) == 8
    again = run_campaign(campaign, out, workers=1, progress=False)
    assert (again["reused"], again["computed"], again["workers"]) == (8, 0, 0)


def test_an_unknown_dotted_key_is_one_line_naming_key_and_file(tmp_path, capsys):
    path = tmp_path / "typo.toml"
    path.write_text(SMALL.replace('"leader.v"', '"leader.speed"'))
    assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert str(path) in err and "grid.leader.speed" in err and "unknown key" in err
    assert not (tmp_path / "out").exists()

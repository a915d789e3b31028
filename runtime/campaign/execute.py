"""Running a campaign: the runs still missing, on Dask, flushed in batches, then its outputs.

:func:`run_campaign` plans every draw (:mod:`runtime.campaign.plan`), takes the output
folder through :func:`runtime.base.owned_dir.owned_dir` (a folder the tool did not
write is refused, as for every command), reads the rows already computed (the folder's
``runs.parquet`` and the journal of a killed run, :mod:`runtime.campaign.store`;
rows that another ``--backend`` computed are refused, not mixed in) and submits one Dask
task per draw that still misses a row
(:func:`runtime.campaign.worker.run_draw`). Rows are flushed to the journal every
``batch`` rows (or :data:`FLUSH_SECONDS`), and at Ctrl-C. A task whose worker died is
one row per controller with the error; so is a run that raised (the worker's row). When
every row is there (one per run of the plan, checked: two runs with one run key are
refused before anything runs), the folder receives ``runs.parquet``, ``summary.json``
(:mod:`runtime.campaign.summary`; strict JSON: a non-finite number is ``null``, named in
its ``non_finite`` section, :mod:`runtime.base.strict_json`), ``report.html``
(:mod:`runtime.campaign.report`),
the scenario file of each worst draw under ``worst/`` and a copy of the campaign file,
and the journal is removed.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable, Iterable
from contextlib import suppress
from dataclasses import dataclass
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.base.owned_dir import owned_dir
from runtime.base.strict_json import dumps, strict_document
from runtime.campaign.cluster import START_SECONDS, connect
from runtime.campaign.plan import Draw, code_fingerprint, draws
from runtime.campaign.progress import CampaignProgress
from runtime.campaign.spec import Campaign
from runtime.campaign.store import RUNS, Journal, read_rows, write_parquet
from runtime.campaign.summary import succeeded, summarise
from runtime.campaign.worker import Task, base_row, run_draw, warm_c_library

#: Rows per batch flushed to the journal (``--batch``).
BATCH = 200
#: A batch is also flushed when its first row is older than this [s].
FLUSH_SECONDS = 10.0
SUMMARY = "summary.json"
REPORT = "report.html"
WORST_DIR = "worst"
#: Seconds to wait for the thread importing the report's modules (then the import is
#: done, or fails with its error, where the report is written).
REPORT_IMPORT_SECONDS = 120.0


@dataclass
class Progressed:
    """What this invocation did: rows computed here, rows reused, its wall time."""

    computed: int = 0
    reused: int = 0
    seconds: float = 0.0
    workers: int = 0


def _tasks(
    campaign: Campaign, plan: list[Draw], code: str, have: set[str]
) -> tuple[list[Task], dict[str, Draw]]:
    """The draws that miss a row of ``have`` as tasks, and every run's draw by run key
    (two runs of the plan with one key, which would be one row, are an error)."""
    tasks = []
    by_key: dict[str, Draw] = {}
    for d in plan:
        runs = tuple((c, d.run_key(c, code)) for c in campaign.controllers)
        for _, k in runs:
            if k in by_key:
                raise FormationError(
                    f"campaign {campaign.name!r}: draws g{by_key[k].point}-d{by_key[k].draw} "
                    f"and g{d.point}-d{d.draw} are the same run (one scenario text); "
                    "nothing was run"
                )
            by_key[k] = d
        missing = tuple((c, k) for c, k in runs if k not in have)
        if missing:
            tasks.append(
                Task(
                    d.point,
                    d.draw,
                    d.seed,
                    d.scenario_text,
                    f"{campaign.name}/g{d.point}-d{d.draw}.toml",
                    campaign.backend,
                    missing,
                    campaign.plant,
                )
            )
    return tasks, by_key


def _died(task: Task, exc: BaseException) -> list[dict[str, object]]:
    """The rows of a task whose worker died (or that Dask could not run)."""
    what = f"the worker running this draw failed: {type(exc).__name__}: {exc}"
    return [base_row(task, c, k) | {"error": what[:2000]} for c, k in task.runs]


#: Most draws in one Dask task (:func:`chunks`).
MAX_CHUNK = 32
#: At least this many tasks per worker, for the load balance at the end.
TASKS_PER_WORKER = 8
#: Seconds the cluster may be without a worker while draws wait (a local worker that
#: died is started again within :data:`runtime.campaign.cluster.START_SECONDS`); then
#: the draws not yet run are failed rows.
NO_WORKER_SECONDS = START_SECONDS
#: Seconds between two checks that the cluster has a worker.
LIVENESS_SECONDS = 1.0
#: Seconds between two looks at the futures that ended.
POLL_SECONDS = 0.05
#: Seconds to fetch a finished chunk's rows from its worker (a chunk whose rows cannot
#: be fetched is one whose worker died).
RESULT_SECONDS = 120.0


def chunks(tasks: list[Task], workers: int) -> list[list[Task]]:
    """``tasks`` in consecutive groups of equal size, one Dask task each: at least
    :data:`TASKS_PER_WORKER` groups per worker (while there are tasks), at most
    :data:`MAX_CHUNK` draws in one. Each Dask task costs the client and the scheduler
    ~6 ms of CPU, which a draw per task takes from the workers on a small machine."""
    size = max(1, min(MAX_CHUNK, len(tasks) // max(1, workers * TASKS_PER_WORKER)))
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


def run_chunk(
    run: Callable[[Task], list[dict[str, object]]], tasks: list[Task]
) -> list[dict[str, object]]:
    """What a Dask task runs: ``run`` of each of ``tasks``, their rows in order."""
    return [row for task in tasks for row in run(task)]


class ClusterLost(Exception):
    """The cluster has had no worker for :data:`NO_WORKER_SECONDS` while draws waited."""


class Liveness:
    """Whether the Dask cluster of ``client`` still has a worker, checked at most every
    :data:`LIVENESS_SECONDS`: :meth:`check` raises :class:`ClusterLost` once no worker
    has been alive for ``grace`` seconds (nannies that could not restart their dead
    workers, an external cluster whose workers all left)."""

    def __init__(self, client: object, grace: float) -> None:
        self.client = client
        self.grace = grace
        self._checked = -math.inf
        self._since: float | None = None

    def check(self) -> None:
        now = time.monotonic()
        if now - self._checked < LIVENESS_SECONDS:
            return
        self._checked = now
        try:
            alive = _n_workers(self.client) > 0
        except Exception:  # the scheduler is gone: no worker will run anything
            alive = False
        if alive:
            self._since = None
        elif self._since is None:
            self._since = now
        elif now - self._since >= self.grace:
            raise ClusterLost(
                f"the Dask cluster has had no worker for {self.grace:g} s (its workers "
                "died and none was started again); --retry-failed runs this draw again"
            )


def _next(pending: object, alive: Liveness) -> object | None:
    """The next future of the :class:`distributed.as_completed` ``pending`` to end (None
    when none is left), checking ``alive`` while it waits."""
    while not pending.has_ready():  # type: ignore[attr-defined]
        if pending.is_empty():  # type: ignore[attr-defined]
            return None
        alive.check()
        time.sleep(POLL_SECONDS)
    return next(pending)  # type: ignore[call-overload]


def execute(
    client: object,
    tasks: list[Task],
    on_rows: Callable[[list[dict[str, object]]], None],
    run: Callable[[Task], list[dict[str, object]]] = run_draw,
    workers: int = 1,
) -> None:
    """Run ``tasks`` on the Dask ``client`` in :func:`chunks` for ``workers``; ``on_rows``
    gets each chunk's rows as it ends. A chunk whose worker died is run again one draw
    per Dask task; a draw that fails so is run once more at the end, alone on the
    cluster (a draw queued on a worker that another draw killed counts as failed there
    too), so only a draw that kills its worker by itself becomes failed rows. Nothing
    waits without a bound: a cluster left without a worker for :data:`NO_WORKER_SECONDS`
    (:class:`Liveness`) makes every draw not yet run failed rows that say so."""
    from distributed import as_completed

    if not tasks:
        return
    alive = Liveness(client, NO_WORKER_SECONDS)
    groups = chunks(tasks, workers)
    futures = client.map(run_chunk, [run] * len(groups), groups, pure=False)  # type: ignore[attr-defined]
    #: the draws of every future not handled yet, by key
    group_of = {f.key: g for f, g in zip(futures, groups, strict=True)}
    pending = as_completed(futures)
    submitted = list(futures)
    dead: list[Task] = []
    try:
        while (future := _next(pending, alive)) is not None:
            group = group_of.pop(future.key)  # type: ignore[attr-defined]
            try:
                rows = future.result(timeout=RESULT_SECONDS)  # type: ignore[attr-defined]
            except Exception:  # KilledWorker, a lost connection, its data lost
                if len(group) > 1:  # again, a draw per task: only the culprit fails
                    for task in group:
                        again = client.submit(run_chunk, run, [task], pure=False)  # type: ignore[attr-defined]
                        group_of[again.key] = [task]
                        submitted.append(again)
                        pending.add(again)
                else:
                    dead.append(group[0])
                continue
            finally:
                future.release()  # type: ignore[attr-defined]
            on_rows(rows)
        while dead:  # one at a time: nothing else runs beside it
            alone = client.submit(run_chunk, run, [dead[0]], pure=False)  # type: ignore[attr-defined]
            submitted.append(alone)
            _next(as_completed([alone]), alive)
            try:
                rows = alone.result(timeout=RESULT_SECONDS)
            except Exception as exc:
                rows = _died(dead[0], exc)
            alone.release()
            dead.pop(0)
            on_rows(rows)
    except ClusterLost as lost:
        for task in [t for group in group_of.values() for t in group] + dead:
            on_rows([base_row(task, c, k) | {"error": str(lost)} for c, k in task.runs])
    finally:
        with suppress(Exception):  # the client may be closing (Ctrl-C)
            client.cancel(submitted)  # type: ignore[attr-defined]


def _refuse_another_backend(campaign: Campaign, kept: Iterable[dict], out: Path) -> None:
    """Rows of ``out`` that this run would reuse but another backend computed: an error
    (the folder's rows and summary name one backend)."""
    other: dict[str, int] = {}
    for row in kept:
        backend = row.get("backend")
        if backend is not None and backend != campaign.backend:
            other[str(backend)] = other.get(str(backend), 0) + 1
    if other:
        found = ", ".join(f"{n} with --backend {b}" for b, n in sorted(other.items()))
        first = sorted(other)[0]
        raise FormationError(
            f"{out} holds rows of this campaign computed {found}, and this run asks for "
            f"--backend {campaign.backend}: resume with --backend {first}, or give another --out"
        )


def _load_report() -> None:
    """Import :mod:`runtime.campaign.report` (and matplotlib, ~1 s), in a thread."""
    with suppress(Exception):  # an import error is raised where the report is written
        import runtime.campaign.report  # noqa: F401


def _n_workers(client: object) -> int:
    return len(client.scheduler_info(n_workers=-1)["workers"])  # type: ignore[attr-defined]


def _order(campaign: Campaign, rows: list[dict]) -> list[dict]:
    rank = {c: j for j, c in enumerate(campaign.controllers)}
    return sorted(rows, key=lambda r: (int(r["point"]), int(r["draw"]), rank[r["controller"]]))


def run_campaign(
    campaign: Campaign,
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    batch: int = BATCH,
    force: bool = False,
    retry_failed: bool = False,
    progress: bool = True,
    command: str = "formation campaign",
    client: object | None = None,
    run: Callable[[Task], list[dict[str, object]]] = run_draw,
) -> dict:
    """Run what ``campaign`` still misses in ``out`` and write its outputs; the summary.

    ``client``: a Dask client to run on (default: :func:`runtime.campaign.cluster.connect`
    of ``workers`` / ``scheduler``, started only when a row is missing)."""
    start = time.perf_counter()
    code = code_fingerprint()
    if campaign.plant is not None:  # the plant is a part of what a run key stands for
        code = f"{code}/plant={campaign.plant}"
    plan = list(draws(campaign))
    done = Progressed()
    with owned_dir(out, command=command, force=force) as staging:
        journal = Journal(out)
        previous = read_rows(Path(os.path.realpath(out)) / RUNS) + journal.rows()
        tasks, by_key = _tasks(campaign, plan, code, set())
        kept: dict[str, dict] = {}
        for row in previous:
            key = str(row.get("run_key"))
            if key in by_key and not (retry_failed and row.get("error")):
                kept[key] = row
        _refuse_another_backend(campaign, kept.values(), out)
        tasks, _ = _tasks(campaign, plan, code, set(kept))
        done.reused = len(kept)
        rows = dict(kept)
        pending: list[dict[str, object]] = []
        first_pending = [0.0]
        bar = CampaignProgress(campaign.n_runs, done.reused) if progress else None

        def flush() -> None:
            journal.write(pending)
            pending.clear()

        def on_rows(new: list[dict[str, object]]) -> None:
            for row in new:
                row |= by_key[str(row["run_key"])].values
                rows[str(row["run_key"])] = row
            if not pending:
                first_pending[0] = time.perf_counter()
            pending.extend(new)
            done.computed += len(new)
            if bar:
                bar.advance(len(new), sum(bool(r.get("error")) for r in new))
            if len(pending) >= batch or time.perf_counter() - first_pending[0] > FLUSH_SECONDS:
                flush()

        # the report's modules (matplotlib) load while the runs run, not after them
        preload = threading.Thread(target=_load_report, name="formation-report-import", daemon=True)
        preload.start()
        if tasks and campaign.backend == "c":
            with suppress(Exception):  # a scenario that cannot run: its rows will say why
                warm_c_library(tasks[0].scenario_text, tasks[0].source, campaign.controllers[0])
        try:
            if tasks and client is not None:
                done.workers = _n_workers(client)
                execute(client, tasks, on_rows, run, done.workers)
            elif tasks:
                with connect(workers, scheduler) as own:
                    done.workers = _n_workers(own)
                    execute(own, tasks, on_rows, run, done.workers)
        finally:
            flush()
            if bar:
                bar.close()
        ordered = _order(campaign, list(rows.values()))
        if len(ordered) != campaign.n_runs:  # the journal keeps every row computed
            raise FormationError(
                f"campaign {campaign.name!r}: {len(ordered)} rows for its "
                f"{campaign.n_runs} runs; {out} was not written"
            )
        for row in ordered:
            row["success"] = succeeded(row, campaign.success)
        write_parquet(ordered, staging / RUNS)
        done.seconds = time.perf_counter() - start
        summary = strict_document(
            summarise(
                campaign,
                ordered,
                {
                    "computed": done.computed,
                    "reused": done.reused,
                    "wall_time": done.seconds,
                    "runs_per_second": done.computed / done.seconds if done.computed else None,
                    "workers": done.workers,
                    "backend": campaign.backend,
                    "plant": campaign.plant,
                },
            )
        )
        (staging / SUMMARY).write_text(dumps(summary, indent=2, sort_keys=True) + "\n")
        (staging / "campaign.toml").write_text(campaign.text or "")
        preload.join(timeout=REPORT_IMPORT_SECONDS)
        from runtime.campaign.report import write_report

        by_index = {d.point * campaign.draws + d.draw: d for d in plan}
        write_report(campaign, ordered, summary, by_index, staging, Path(out))
    journal.remove()
    return summary

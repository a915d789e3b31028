"""Where a campaign runs: a local Dask cluster the tool starts, or an existing one.

:func:`connect` yields a :class:`distributed.Client`:

- with no scheduler address, of a :class:`distributed.LocalCluster` of ``workers``
  worker processes (default: one per core), one thread each; its scheduler, its
  workers, their nannies and every dashboard listen on 127.0.0.1 only, on ports the
  system picks (``host="127.0.0.1"``, ``dashboard_address="127.0.0.1:0"``,
  ``worker_dashboard_address="127.0.0.1:0"``); every worker has :data:`START_SECONDS`
  to start (then the start is an error); a draw whose worker dies is tried on one more
  worker (:data:`ALLOWED_FAILURES`), then recorded as failed rows; the cluster ends
  with the block;
- with ``scheduler = "tcp://HOST:PORT"``, of that cluster unchanged (started with
  ``dask scheduler`` / ``dask worker``, or by dask-jobqueue); it waits for a first worker
  and checks that the workers can import this tool.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import dask
from distributed import Client, LocalCluster, WorkerPlugin

from runtime.base.errors import FormationError

LOCALHOST = "127.0.0.1"
#: Times a task may lose its worker before it is a failed row (local clusters).
ALLOWED_FAILURES = 1
#: The Dask settings of the local cluster:
#: - a draw whose worker died is tried on one more worker, then recorded as failed;
#: - the workers' environment keeps Dask's one BLAS/OpenMP thread per worker but not its
#:   ``MALLOC_TRIM_THRESHOLD_``: setting it turns off glibc's adaptive mmap threshold, so
#:   every run's log buffers (~10 MB for 20 s) would be mapped and faulted in afresh
#:   (+14 ms, ~20 %, per 20 s line-circle run, measured);
#: - no statistical profiler in the workers (a diagnostic that samples every 10 ms);
#: - a worker that died is started again by its nanny only: the cluster's own closing of
#:   a nanny whose worker has not joined again within ``lost-worker-timeout`` (15 s by
#:   default, from each death: it fired while a nanny was starting its worker again
#:   after a later death, and left the cluster without workers) is put off for good.
LOCAL_CONFIG = {
    "distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
    "distributed.deploy.lost-worker-timeout": "3650 days",
    "distributed.nanny.pre-spawn-environ": {
        "OMP_NUM_THREADS": 1,
        "MKL_NUM_THREADS": 1,
        "OPENBLAS_NUM_THREADS": 1,
    },
    "distributed.worker.profile.enabled": False,
}
#: Seconds to wait for an existing cluster's first worker.
WAIT_FOR_WORKERS = 60.0
#: Seconds a local worker process may take to start and join its scheduler (at the
#: cluster's start and when its nanny starts it again after it died): a fresh Python
#: process importing Dask, NumPy and CasADi takes ~3 s on a quiet core and several
#: times that beside other work. A worker that is not up by then makes the cluster's
#: start an error (:func:`connect`) and, after a death, leaves its draws to
#: :class:`runtime.campaign.execute.Liveness`.
START_SECONDS = 300.0
#: Seconds for a probe run on every worker of an existing cluster, and for closing a
#: local cluster.
CALL_SECONDS = 60.0


def default_workers() -> int:
    """One worker per core the process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _probe() -> str:
    """Run on a worker: the version of the tool it imports."""
    import runtime.campaign.worker  # noqa: F401  (what the campaign's tasks call)
    from runtime.base.owned_dir import tool_version

    return tool_version()


class IgnoreCtrlC(WorkerPlugin):
    """Local workers ignore Ctrl-C: the campaign's own process stops them (and keeps the
    rows done); the terminal's SIGINT reaches the whole process group."""

    name = "formation-ignore-ctrl-c"

    def setup(self, worker: object) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def connect(workers: int | None = None, scheduler: str | None = None) -> Iterator[Client]:
    """A Dask client of a local cluster or of ``scheduler`` (module docstring)."""
    if scheduler is None:
        n = default_workers() if workers is None else workers
        if n < 1:
            raise FormationError(f"--workers must be >= 1, got {n}")
        slow = FormationError(
            f"the local Dask workers did not start within {START_SECONDS:g} s "
            "(the machine is overloaded: try fewer --workers)"
        )
        # the settings hold while the cluster lives: some are read when a worker dies
        with dask.config.set(LOCAL_CONFIG):
            try:
                cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host=LOCALHOST,
                    dashboard_address=f"{LOCALHOST}:0",
                    worker_dashboard_address=f"{LOCALHOST}:0",
                    silence_logs=logging.ERROR,
                    death_timeout=START_SECONDS,
                )
            except TimeoutError:
                raise slow from None
            try:
                with Client(cluster) as client:
                    try:
                        client.wait_for_workers(n, timeout=START_SECONDS)
                    except TimeoutError:
                        raise slow from None
                    client.register_plugin(IgnoreCtrlC())
                    yield client
            finally:
                cluster.close(timeout=CALL_SECONDS)
        return
    if not scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        raise FormationError(f"--scheduler {scheduler!r}: expected an address tcp://HOST:PORT")
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise FormationError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    with client:
        try:
            client.wait_for_workers(1, timeout=WAIT_FOR_WORKERS)
        except TimeoutError:
            raise FormationError(
                f"--scheduler {scheduler}: no worker joined within {WAIT_FOR_WORKERS:g} s "
                "(start one with `dask worker " + scheduler + "`)"
            ) from None
        try:
            client.run(_probe, callback_timeout=CALL_SECONDS)
        except TimeoutError:
            raise FormationError(
                f"--scheduler {scheduler}: the workers did not answer within {CALL_SECONDS:g} s"
            ) from None
        except ImportError as exc:
            raise FormationError(
                f"--scheduler {scheduler}: a worker cannot import formation-smc ({exc}); "
                "install it in the workers' environment"
            ) from None
        yield client

"""The C backend's cache is verified, not trusted, and Ctrl-C stops a C run promptly.

Every cache entry records the SHA-256 of its library and the layout it is built
for; a truncated library (SIGBUS when loaded), another scenario's library, a
deleted library or a missing record are each detected before the library is
loaded, rebuilt with one line on stderr, and the run's numbers are those of the
Python backend. A cache folder that cannot be written gives way to a private
temporary cache with one line on stderr. Ctrl-C (SIGINT) ends a C run between two
chunks of periods: the run returns the periods it logged with the stop reason
``interrupted``, and the CLI writes that log and exits 130.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pty
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from runtime.base.paths import REPO_ROOT
from runtime.model.functions import load_model_functions
from runtime.scenario.spec import load_scenario
from runtime.sim import csim
from runtime.sim.simulate import simulate
from runtime.team.step import team_plant_function

SHORT = 0.05  # s: 50 periods


@pytest.fixture(scope="module")
def funcs():
    return load_model_functions("paper")


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    """A fresh cache and no library loaded in this process yet."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("FORMATION_CACHE", str(folder))
    monkeypatch.setattr(csim, "_loaded", {})
    return folder


def _scenario(name: str, duration: float = SHORT):
    return dataclasses.replace(load_scenario(name), duration=duration)


def _entry(sc, funcs) -> Path:
    plant = team_plant_function(sc, funcs)
    cc = csim.find_compiler(os.environ.get("CC", "gcc"))
    return csim.cache_dir() / csim.cache_key(sc, funcs, plant, cc)


def _put(path: Path, data: bytes) -> None:
    """Replace ``path`` by a new file (the old one may be mapped by this process: writing
    into it would pull the library from under the running test)."""
    new = path.with_name(path.name + ".new")
    new.write_bytes(data)
    os.replace(new, path)


def _same(a, b) -> None:
    for k in ("q", "l", "psi", "s", "u", "d_hat"):
        assert np.array_equal(getattr(a.log, k), getattr(b.log, k)), k


def _rerun(sc, funcs, capsys, reference):
    """A new process's run (nothing loaded): its numbers and its stderr."""
    csim._loaded.clear()
    run = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    _same(run, reference)
    return capsys.readouterr().err


def test_entry_records_the_library_checksum_and_layout(funcs, cache):
    sc = _scenario("pentagon-line")
    simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    entry = _entry(sc, funcs)
    record = json.loads((entry / csim.ENTRY).read_text())
    import hashlib

    assert record["sha256"] == hashlib.sha256((entry / csim.LIBRARY).read_bytes()).hexdigest()
    assert record["layout"]["n_robots"] == 5 and record["layout"]["n_followers"] == 4
    assert record["layout"]["leader_index"] == [0, 0, 0, 0]
    assert record["layout"]["model"] == "paper"
    assert record["layout"]["fuzzy"] == {"n_inputs": 4, "n_levels": 5}  # eq. 9-12
    # the library says the same about itself
    lib = csim._loaded[next(iter(csim._loaded))]
    lib.formation_sim_layout.restype = __import__("ctypes").c_char_p
    assert json.loads(lib.formation_sim_layout().decode()) == record["layout"]


@pytest.mark.parametrize("damage", ["truncate", "delete", "no-record", "garbage-record"])
def test_a_damaged_entry_is_rebuilt(funcs, cache, capsys, damage):
    sc = _scenario("line-circle")
    py = simulate(sc, "ra-smc", funcs, progress=False)
    simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    capsys.readouterr()
    entry = _entry(sc, funcs)
    lib = entry / csim.LIBRARY
    if damage == "truncate":  # dlopen of this gave SIGBUS
        _put(lib, lib.read_bytes()[:4096])
    elif damage == "delete":  # gave a permanent 'Directory not empty'
        lib.unlink()
    elif damage == "no-record":
        (entry / csim.ENTRY).unlink()
    else:
        _put(entry / csim.ENTRY, b"{not json")
    err = _rerun(sc, funcs, capsys, py)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "rebuilding" in lines[0] and str(entry) in lines[0], err
    assert csim.entry_problem(entry, csim.layout_of(sc, "paper")) is None
    assert _rerun(sc, funcs, capsys, py) == ""  # the rebuilt entry is a plain hit


def test_another_scenarios_library_is_not_loaded(funcs, cache, capsys):
    """Pentagon's library (5 robots) in line-circle's entry (3 robots): with its record
    too, or alone; either way it is rebuilt before being called."""
    small, big = _scenario("line-circle"), _scenario("pentagon-line")
    py = simulate(small, "ra-smc", funcs, progress=False)
    for sc in (small, big):
        simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    capsys.readouterr()
    mine, theirs = _entry(small, funcs), _entry(big, funcs)
    _put(mine / csim.LIBRARY, (theirs / csim.LIBRARY).read_bytes())
    err = _rerun(small, funcs, capsys, py)
    assert "does not match its SHA-256" in err and err.count("\n") == 1
    _put(mine / csim.LIBRARY, (theirs / csim.LIBRARY).read_bytes())
    _put(mine / csim.ENTRY, (theirs / csim.ENTRY).read_bytes())
    err = _rerun(small, funcs, capsys, py)
    assert "another layout" in err and err.count("\n") == 1


def test_a_record_forged_for_a_foreign_library_is_caught_before_loading(
    funcs, cache, capsys, tmp_path
):
    """A record that matches the foreign library's checksum and claims our layout: its
    MAC (runtime/ccode/cache_verify.py) does not match, so it is never loaded."""
    small, big = _scenario("line-circle"), _scenario("pentagon-line")
    py = simulate(small, "ra-smc", funcs, progress=False)
    for sc in (small, big):
        simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    capsys.readouterr()
    mine, theirs = _entry(small, funcs), _entry(big, funcs)
    _put(mine / csim.LIBRARY, (theirs / csim.LIBRARY).read_bytes())
    record = json.loads((mine / csim.ENTRY).read_text())
    record["sha256"] = json.loads((theirs / csim.ENTRY).read_text())["sha256"]
    (mine / csim.ENTRY).write_text(json.dumps(record))
    # a new process: this one holds line-circle's library under that path already
    res = _cli(cache, tmp_path / "out")
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    assert "not signed by this user's cache key" in res.stderr and res.stderr.count("\n") == 1
    with np.load(tmp_path / "out" / "log-ra-smc.npz") as log:
        assert np.array_equal(log["l"], py.log.l) and np.array_equal(log["u"], py.log.u)
    assert csim.entry_problem(mine, csim.layout_of(small, "paper")) is None


def _cli(cache: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    """``formation simulate line-circle --backend c`` (ra-smc, 0.05 s) in a new process."""
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "runtime.cli",
            "simulate",
            "line-circle",
            "--backend",
            "c",
            "--controller",
            "ra-smc",
            "--duration",
            str(SHORT),
            "--no-figures",
            "--out",
            str(out),
            *extra,
        ],
        cwd=REPO_ROOT,
        env={**os.environ, "FORMATION_CACHE": str(cache)},
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.parametrize("where", ["under-a-file", "is-a-file"])
def test_an_unwritable_cache_falls_back_to_a_private_one(
    funcs, tmp_path, monkeypatch, capsys, where
):
    blocker = tmp_path / "plain-file"
    blocker.write_text("not a folder\n")
    cache = blocker / "cache" if where == "under-a-file" else blocker
    monkeypatch.setenv("FORMATION_CACHE", str(cache))
    monkeypatch.setattr(csim, "_loaded", {})
    sc = _scenario("line-circle")
    py = simulate(sc, "ra-smc", funcs, progress=False)
    c = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    _same(c, py)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "private temporary cache" in err and str(cache) in err, err
    assert blocker.read_text() == "not a folder\n"


def test_cli_with_an_unwritable_cache_runs(tmp_path):
    blocker = tmp_path / "plain-file"
    blocker.write_text("x")
    res = _cli(blocker / "cache", tmp_path / "out")
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    assert res.stderr.count("private temporary cache") == 1


# ------------------------------------------------------------------------ Ctrl-C


def test_sigint_stops_a_c_run_within_0_2_s_and_keeps_its_log(funcs, cache, monkeypatch):
    """SIGINT half a second into a run of 1000 s (about 10 s of C): the C loop returns
    within 0.2 s of the signal, the run reports ``interrupted`` with the periods it
    logged, and they equal the Python backend's first periods bit for bit."""
    sc = _scenario("line-circle")
    simulate(sc, "ra-smc", funcs, progress=False, backend="c")  # compile first
    long = dataclasses.replace(sc, duration=1000.0)
    sent: list[float] = []
    returned: list[float] = []
    inner = csim.run

    def timed(*args, **kwargs):
        try:
            return inner(*args, **kwargs)
        finally:
            returned.append(time.perf_counter())

    monkeypatch.setattr(csim, "run", timed)

    def fire():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.5, fire)
    timer.start()
    try:
        run = simulate(long, "ra-smc", funcs, progress=False, backend="c")
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C escaped the C run, its log lost")
    finally:
        timer.cancel()
    latency = returned[0] - sent[0]
    assert latency < 0.2, f"the C loop ran on {latency:.3f} s after SIGINT"
    assert run.interrupted and run.stop.follower is None
    n = run.log.t.size
    assert 0 < n < 1_000_000 and run.stop.time == pytest.approx(n * sc.controller_period)
    py = simulate(
        dataclasses.replace(sc, duration=n * sc.controller_period), "ra-smc", funcs, progress=False
    )
    assert py.log.t.size == n
    _same(run, py)


def test_cli_sigint_writes_the_partial_log_and_exits_130(funcs, cache, tmp_path):
    """The CLI under a terminal (its progress bar tells the loop is running): SIGINT,
    exit 130 within 1 s, the log of the periods run is written."""
    sc = _scenario("line-circle")
    simulate(sc, "ra-smc", funcs, progress=False, backend="c")  # compile first
    out = tmp_path / "out"
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "runtime.cli",
            "simulate",
            "line-circle",
            "--backend",
            "c",
            "--controller",
            "ra-smc",
            "--duration",
            "1000",
            "--no-figures",
            "--out",
            str(out),
        ],
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE,
        stderr=slave,
        text=True,
    )
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 120
    try:
        while b"%" not in seen and time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 1.0)
            if ready:
                try:
                    seen += os.read(master, 4096)
                except OSError:  # the process is gone
                    break
        assert b"%" in seen, seen
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        elapsed = time.monotonic() - sent
        while True:  # the rest of its stderr
            ready, _, _ = select.select([master], [], [], 0.2)
            if not ready:
                break
            try:
                chunk = os.read(master, 4096)
            except OSError:
                break
            if not chunk:
                break
            seen += chunk
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    err = seen.decode(errors="replace")
    assert proc.returncode == 130, err
    assert elapsed < 1.0, f"exit {elapsed:.2f} s after SIGINT"
    assert "formation simulate: interrupted" in err and "Traceback" not in err
    assert "stopped at t =" in err and "interrupted" in err
    assert not out.exists()  # an interrupted run leaves --out as it was
    with np.load(tmp_path / "out.interrupted" / "log-ra-smc.npz") as log:
        assert log["t"].size > 0 and log["l"].shape[0] == log["t"].size

"""Runs that cannot be run are refused in one line; stops and ids say what they mean.

An infinite duration, a duration whose log does not fit in memory (1e12 s: 14 PiB
of one array) and a plant step of 1e-300 s (1e297 unrolled RK4 steps per period)
each give ``formation simulate: error: ...`` and exit 2 before anything is
allocated; the log's size is estimated from duration, period, team size and
``--log-every`` and equals the arrays the run allocates. Robot numbers fit a C int
(a follower numbered above 2**63 wrote a log that ``np.load`` opens only with
pickle). A scenario file without a ``name`` key whose stem is no scenario name
says so. A non-finite stop names the follower whose values alone are the cause,
in both backends.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from runtime.base.errors import FormationError
from runtime.cli import main
from runtime.model.functions import load_model_functions
from runtime.scenario.spec import SCENARIO_DIR, load_scenario, parse_scenario
from runtime.sim import resources
from runtime.sim.backends import python as python_backend
from runtime.sim.simulate import log_bytes, simulate

LINE_CIRCLE = (SCENARIO_DIR / "line-circle.toml").read_text()


@pytest.fixture(scope="module")
def funcs():
    return load_model_functions("paper")


def _cli_error(argv: list[str], capsys) -> str:
    """The one line of a refused command (exit 2, no traceback)."""
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("formation simulate: error: "), err
    return lines[0]


def _variant(tmp_path: Path, old: str, new: str, name: str = "variant.toml") -> Path:
    assert old in LINE_CIRCLE
    path = tmp_path / name
    path.write_text(LINE_CIRCLE.replace(old, new))
    return path


def test_infinite_duration_is_one_line(tmp_path, capsys):
    line = _cli_error(
        [
            "simulate",
            "line-circle",
            "--duration",
            "inf",
            "--no-figures",
            "--out",
            str(tmp_path / "out"),
        ],
        capsys,
    )
    assert "--duration must be a finite number > 0, got inf" in line
    path = _variant(tmp_path, "duration = 20.0", "duration = inf")
    line = _cli_error(
        ["simulate", str(path), "--no-figures", "--out", str(tmp_path / "out")], capsys
    )
    assert "'duration'" in line and "finite" in line


def test_a_log_larger_than_memory_is_refused_with_the_numbers(tmp_path, capsys, monkeypatch):
    """1e12 s of line-circle: 1e15 periods x (2 followers ... 85 rows) x 8 B, twice."""
    have_now = resources.available_memory()
    monkeypatch.setattr(resources, "available_memory", lambda: have_now)
    path = _variant(tmp_path, "duration = 20.0", "duration = 1e12")
    sc = load_scenario(path)
    # F = 2 followers (l, psi, s, u, d, d_hat, theta_norm; seen: l, psi, own state, the
    # leader's message), u_leader, N = 3 robots (X, u_plant, at_limit)
    rows = 2 * (1 + 1 + 2 + 2 + 2 + 2 + 2) + 2 * (1 + 1 + 6 + 8) + 2 + 3 * (6 + 2 + 1)
    assert log_bytes(sc, 1) == 8 * 10**15 * rows
    line = _cli_error(
        ["simulate", str(path), "--no-figures", "--out", str(tmp_path / "out")], capsys
    )
    assert f"needs 1.21e+03 PiB ({2 * 8 * 10**15 * rows} bytes)" in line
    assert "available" in line and "--log-every" in line
    have = int(line.split("PiB (")[1].split(" bytes) are available")[0].split("(")[-1])
    assert have == have_now


def test_the_memory_estimate_is_what_a_run_allocates(funcs, monkeypatch):
    """The estimate equals the bytes of the arrays the run fills (decimated too); a run
    just above the memory said available is refused, one just below runs."""
    sc = dataclasses.replace(load_scenario("pentagon-line"), duration=0.05)
    stores: list[dict] = []
    inner = python_backend._chunks

    def spy(plan, rec):
        stores.append(rec.store)
        return inner(plan, rec)

    monkeypatch.setattr(python_backend, "_chunks", spy)
    for every in (1, 3):
        simulate(sc, "smc", funcs, progress=False, log_every=every)
        assert log_bytes(sc, every) == sum(a.nbytes for a in stores[-1].values())
        # 4 followers: l, psi 1 row, s, u, d, d_hat, theta_norm 2 rows each, l_seen,
        # psi_seen 1, x_seen 6, leader_seen 8; u_leader 2; 5 robots: X 6, u_plant 2,
        # at_limit 1
        assert log_bytes(sc, every) == 8 * (-(-50 // every)) * (4 * (12 + 16) + 2 + 5 * 9)
    need = 2 * log_bytes(sc, 1)
    monkeypatch.setattr(resources, "available_memory", lambda: need - 1)
    with pytest.raises(FormationError, match=f"needs .* \\({need} bytes\\)"):
        simulate(sc, "smc", funcs, progress=False)
    monkeypatch.setattr(resources, "available_memory", lambda: need)
    assert simulate(sc, "smc", funcs, progress=False).completed


def test_a_tiny_plant_step_is_one_line(tmp_path, capsys):
    path = _variant(tmp_path, "dt = 1e-3", "dt = 1e-300")
    line = _cli_error(
        ["simulate", str(path), "--no-figures", "--out", str(tmp_path / "out")], capsys
    )
    assert "key 'dt'" in line and "1e+297 plant steps per controller period" in line
    line = _cli_error(
        [
            "simulate",
            "line-circle",
            "--dt",
            "1e-300",
            "--no-figures",
            "--out",
            str(tmp_path / "out"),
        ],
        capsys,
    )
    assert "at most 10000" in line


@pytest.mark.parametrize("key", ["leader", "follower"])
def test_robot_numbers_fit_an_int(tmp_path, capsys, key):
    if key == "leader":
        text = LINE_CIRCLE.replace("[leader]\nid = 1", f"[leader]\nid = {2**63 + 5}")
        where = "leader.id"
    else:
        text = LINE_CIRCLE.replace("id = 2", f"id = {2**63 + 5}")
        where = "followers[0].id"
    assert text != LINE_CIRCLE
    path = tmp_path / "big-ids.toml"
    path.write_text(text)
    line = _cli_error(
        ["simulate", str(path), "--no-figures", "--out", str(tmp_path / "out")], capsys
    )
    assert f"key '{where}'" in line and "robot numbers go up to 2147483647" in line
    # the largest allowed number runs and its log opens without pickle
    top = text.replace(str(2**63 + 5), str(2**31 - 1))
    path.write_text(top.replace("duration = 20.0", "duration = 0.01"))
    assert (
        main(
            [
                "simulate",
                str(path),
                "--controller",
                "smc",
                "--no-figures",
                "--out",
                str(tmp_path / "ok"),
            ]
        )
        == 0
    )
    with np.load(tmp_path / "ok" / "log-smc.npz") as log:
        assert (2**31 - 1) in log["robot_ids"].tolist() and log["robot_ids"].dtype == np.int64


def test_a_file_stem_that_is_no_name_says_so(tmp_path, capsys):
    body = LINE_CIRCLE.replace('name = "line-circle"\n', "")
    assert "name =" not in body.split("[leader]")[0]
    path = tmp_path / "my scenario.toml"
    path.write_text(body)
    line = _cli_error(
        ["simulate", str(path), "--no-figures", "--out", str(tmp_path / "out")], capsys
    )
    assert "no 'name' key" in line and "'my scenario'" in line and "key 'name'" not in line
    # with a name key the stem does not matter
    path.write_text('name = "mine"\n' + body)
    assert load_scenario(path).name == "mine"


def test_a_name_with_a_trailing_newline_is_refused():
    with pytest.raises(FormationError, match="key 'name'"):
        parse_scenario(LINE_CIRCLE.replace('name = "line-circle"', 'name = "line-circle\\n"'))


def _two_followers(tmp_path: Path, far: str) -> Path:
    """Leader 1 at rest, followers 4 (0.6 m away) and 9 (``far`` m away) of it."""
    path = tmp_path / "two.toml"
    path.write_text(
        'name = "two"\nduration = 1.0\n[leader]\npose = [0.0, 0.0, 0.0]\nv = 0.0\nw = 0.0\n'
        "[[followers]]\nid = 4\npose = [0.6, 0.0, 0.0]\ndesired = [0.3, 0.5]\n"
        f"[[followers]]\nid = 9\npose = [{far}, 0.0, 0.0]\ndesired = [0.3, -0.5]\n"
    )
    return path


@pytest.mark.parametrize("backend", ["python", "c"])
def test_a_non_finite_stop_names_its_follower(funcs, tmp_path, monkeypatch, backend):
    """Follower 9 starts 1e300 m away: its l^2 overflows at once, follower 4 is fine."""
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    sc = load_scenario(_two_followers(tmp_path, "1e300"))
    run = simulate(sc, "ra-smc", funcs, progress=False, backend=backend)
    assert run.stop is not None and run.stop.follower == 9, run.stop
    assert run.stop.reason == "follower 9: non-finite state or control"
    assert run.stop.time == 0.0 and run.log.t.size == 0


@pytest.mark.parametrize("backend", ["python", "c"])
def test_sigint_keeps_the_log_in_both_backends(funcs, tmp_path, monkeypatch, backend):
    """Ctrl-C half a second into a long run: ``interrupted``, periods > 0, within 1 s."""
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    sc = load_scenario("line-circle")
    simulate(
        dataclasses.replace(sc, duration=0.01), "ra-smc", funcs, progress=False, backend=backend
    )  # compiles the C once
    long = dataclasses.replace(sc, duration=500.0)
    sent: list[float] = []

    def fire():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.5, fire)
    timer.start()
    try:
        run = simulate(long, "ra-smc", funcs, progress=False, backend=backend)
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C escaped the run, its log lost")
    finally:
        timer.cancel()
    assert time.perf_counter() - sent[0] < 1.0
    assert run.interrupted and run.stop.reason == "interrupted" and run.stop.follower is None
    assert 0 < run.log.t.size < 500_000
    assert run.stop.time == pytest.approx(run.log.t.size * sc.controller_period)

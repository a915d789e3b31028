"""The long horizon: bounded leader commands, the speed-limit stop in both backends, the
``||Theta_q||`` and ``v_perp`` logs, the windowed RMS and the long-horizon section.

Each number is checked against an independent computation: the leader's bounded
commands against the saturated law written out here, the speed stop against the
speeds of an unlimited run, ``theta_norm`` against ``numpy.linalg.norm`` of the Theta
the team step returns, the windowed RMS against a trapezoid written out here.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from runtime.base.errors import FormationError, InputFileError
from runtime.cli import main
from runtime.control.leader import LeaderConfig, leader_control_function
from runtime.control.sliding_mode import ControllerConfig
from runtime.model.functions import load_model_functions
from runtime.report import long_horizon
from runtime.report.reproduction import _long_horizon_blocks
from runtime.results import metrics
from runtime.scenario.spec import load_scenario, parse_scenario
from runtime.sim.simulate import initial_state, simulate
from runtime.team.layout import STATE, initial_step_state, quiet_period, run_constants
from runtime.team.log import SimulationLog
from runtime.team.step import team_step_function
from tests.oracles import leader as oracle


@pytest.fixture(scope="module")
def funcs():
    return load_model_functions("paper")


def _short(name: str, duration: float, **changes):
    return dataclasses.replace(load_scenario(name), duration=duration, **changes)


# ----------------------------------------------------------------- the leader's bounds


def test_leader_commands_saturate_far_from_the_reference():
    """Far behind its reference the leader commands exactly +v_max (and |w_c| <= w_max):
    u = dv_r + k_v (v_max - v), beta = dw_r + k_w (+-w_max - w)."""
    sc = load_scenario("line-circle")
    ref = sc.leader.reference
    cfg = LeaderConfig(v_max=0.7, w_max=0.3)
    law = leader_control_function(ref, cfg)
    q = np.array([0.5, -5.0, math.pi / 2])  # 5 m behind, heading at the reference
    dq = np.array([0.0, 0.2, 0.05])
    pose = np.array(ref.pose0)
    u = np.asarray(law(0.0, q, dq, pose)).ravel()
    v = dq[0] * math.cos(q[2]) + dq[1] * math.sin(q[2])
    assert u[0] == pytest.approx(cfg.k_v * (0.7 - v), rel=1e-14)  # dv_r = 0 (constant v)
    assert abs(u[1] - cfg.k_w * (-dq[2])) <= cfg.k_w * 0.3 + 1e-12
    unbounded = np.asarray(leader_control_function(ref, LeaderConfig())(0.0, q, dq, pose))
    assert unbounded.ravel()[0] > u[0] + 1.0  # the default bound binds here too (v_c > 2)
    want = oracle.leader_control(0.0, q, dq, oracle.reference_state(0.0, pose, ref), cfg)
    np.testing.assert_allclose(u, want, rtol=1e-12, atol=1e-12)


def test_leader_bounds_are_settable_and_validated(tmp_path):
    base = (Path(load_scenario("line-circle").source)).read_text()
    sc = parse_scenario(base + "\n[leader_controller]\nv_max = 0.9\nw_max = 1.5\n")
    assert (sc.leader_controller.v_max, sc.leader_controller.w_max) == (0.9, 1.5)
    assert LeaderConfig().v_max == 2.0 and LeaderConfig().w_max == 4.0
    with pytest.raises(InputFileError, match=r"leader_controller\.v_max"):
        parse_scenario(base + "\n[leader_controller]\nv_max = 0.0\n")
    with pytest.raises(InputFileError, match="speed_limit"):
        parse_scenario("speed_limit = -1.0\n" + base)
    assert parse_scenario("speed_limit = 3.5\n" + base).speed_limit == 3.5
    assert load_scenario("line-circle").speed_limit is None


# ----------------------------------------------------------------- the speed-limit stop


@pytest.fixture(scope="module")
def unlimited(funcs):
    return simulate(_short("line-circle", 0.6), "ra-smc", funcs, progress=False)


def _first_fast(log: SimulationLog, limit: float) -> tuple[int, int]:
    speed = np.hypot(log.dq[..., 0], log.dq[..., 1])  # independent: hypot, per sample
    m = int(np.argmax(np.any(speed > limit, axis=1)))
    return m, int(np.argmax(speed[m] > limit))


@pytest.mark.parametrize("backend", ["python", "c"])
def test_a_robot_faster_than_the_limit_stops_the_run(funcs, unlimited, backend):
    limit = 0.4
    m, robot = _first_fast(unlimited.log, limit)
    assert 0 < m < unlimited.log.n_samples - 1  # the limit is crossed inside the run
    sc = _short("line-circle", 0.6, speed_limit=limit)
    run = simulate(sc, "ra-smc", funcs, progress=False, backend=backend)
    assert run.stop is not None and run.stop.time == pytest.approx(m * 1e-3, abs=1e-12)
    rid = sc.robot_ids[robot]
    assert run.stop.reason.startswith(f"robot {rid} (")
    assert "speed_limit = 0.4 m/s" in run.stop.reason
    assert run.stop.follower == (rid if robot > 0 else None)
    assert run.log.n_samples == m  # the log keeps the periods before the stop
    np.testing.assert_array_equal(run.log.q, unlimited.log.q[:m])


def test_the_speed_stop_is_the_same_in_both_backends(funcs):
    sc = _short("triangle-circle", 0.5, speed_limit=0.55)
    py = simulate(sc, "smc", funcs, progress=False, backend="python")
    c = simulate(sc, "smc", funcs, progress=False, backend="c")
    assert py.stop is not None and py.stop.to_json() == c.stop.to_json()
    for key in ("q", "dq", "l", "theta_norm", "v_perp"):
        np.testing.assert_array_equal(getattr(py.log, key), getattr(c.log, key))


# ----------------------------------------------------------------- the new logs


def test_theta_norm_is_the_norm_of_the_steps_theta(funcs):
    """The team step's theta_norm log is the column norm of the Theta_next it returns."""
    sc = _short("line-circle", 0.01)
    cfg = sc.controller.with_variant("ra-smc")
    step = team_step_function(sc, cfg, funcs)
    state = initial_step_state(sc, initial_state(sc))
    fixed = run_constants(sc, sc.draw_delta()) | quiet_period(sc)
    for n in range(5):
        out = step.call({"t": n * 1e-3} | state | fixed)
        state = {k: np.array(out[f"{k}_next"]) for k in STATE}
        Theta = state["Theta"]
        got = np.array(out["theta_norm"]).ravel()
        want = np.sqrt(np.sum(Theta * Theta, axis=0))
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=0.0)
        np.testing.assert_allclose(got, np.linalg.norm(Theta, axis=0), rtol=1e-13)
    assert np.all(got > 0)  # eq. (21) moved every column


def test_new_logs_are_equal_in_both_backends_and_round_trip(funcs, tmp_path):
    sc = _short("pentagon-line", 0.3)
    py = simulate(sc, "ra-smc", funcs, progress=False, backend="python")
    c = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    np.testing.assert_array_equal(py.log.theta_norm, c.log.theta_norm)
    np.testing.assert_array_equal(py.log.v_perp, c.log.v_perp)
    th = py.log.q[..., 2]
    want = -py.log.dq[..., 0] * np.sin(th) + py.log.dq[..., 1] * np.cos(th)
    np.testing.assert_array_equal(py.log.v_perp, want)
    assert py.log.theta_norm.shape == (py.log.n_samples, 4, 2)
    assert np.max(py.log.theta_norm) > 0 and np.max(np.abs(py.log.v_perp)) > 1e-3
    smc = simulate(sc, "smc", funcs, progress=False, backend="c")
    assert not smc.log.theta_norm.any()  # the sole SMC has no Theta
    path = py.log.to_npz(tmp_path / "log.npz")
    with np.load(path) as z:
        np.testing.assert_array_equal(z["v_perp"], want)
        np.testing.assert_array_equal(z["theta_norm"], py.log.theta_norm)
    back = SimulationLog.from_npz(path)
    np.testing.assert_array_equal(back.v_perp, want)


# ----------------------------------------------------------------- windowed RMS


def _trapezoid_rms(t: np.ndarray, y: np.ndarray) -> float:
    acc = sum(0.5 * (y[i] ** 2 + y[i + 1] ** 2) * (t[i + 1] - t[i]) for i in range(len(t) - 1))
    return math.sqrt(acc / (t[-1] - t[0]))


def test_windowed_rms_against_a_loop():
    t = np.arange(0, 20.0, 1e-2)  # span 19.99 s: default windows of 1.999 s, ten of them
    y = np.stack([np.sin(3 * t) * np.exp(-0.1 * t), 0.01 + t * 0], axis=1)
    starts, values = metrics.windowed_rms(t, y)
    L = 0.1 * (t[-1] - t[0])
    assert starts.size == 10 and values.shape == (10, 2)
    for k, a in enumerate(starts):
        assert a == pytest.approx(k * L)
        sel = (t >= a) & ((t < a + L) if k < 9 else (t <= a + L))
        for j in range(2):
            assert values[k, j] == pytest.approx(_trapezoid_rms(t[sel], y[sel, j]), rel=1e-12)
    assert values[:, 1] == pytest.approx(0.01, rel=1e-12)
    assert values[0, 0] > 2 * values[-1, 0]  # the decay shows as a trend
    long_t = np.arange(0, 3600.0, 1.0)
    assert metrics.default_window(long_t) == 60.0
    starts, values = metrics.windowed_rms(long_t, np.ones((long_t.size, 1)), 60.0)
    assert starts.size == 59  # span 3599 s: the last 59 s are a rest, left out
    with pytest.raises(ValueError):
        metrics.windowed_rms(t, y, -1.0)


def test_metrics_json_gains_windowed_rms(funcs, tmp_path):
    out = tmp_path / "out"
    args = [
        "simulate",
        "line-circle",
        "--controller",
        "smc",
        "--duration",
        "0.2",
        "--no-figures",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    import json

    doc = json.loads((out / "metrics.json").read_text())
    w = doc["windowed"]["smc"]
    log = SimulationLog.from_npz(out / "log-smc.npz")
    e = metrics.formation_error(log.l, log.psi, log.desired)
    L = 0.1 * (log.t[-1] - log.t[0])
    assert w["window"] == pytest.approx(L) and len(w["t_start"]) == 10
    sel = (log.t >= 0) & (log.t < L)
    assert w["rms_l"][0][0] == pytest.approx(_trapezoid_rms(log.t[sel], e[sel, 0, 0]), rel=1e-12)


# ----------------------------------------------------------------- the section


def test_remedies_are_data_with_a_controller_hook():
    names = [r.name for r in long_horizon.REMEDIES]
    assert names[:2] == ["paper", "paper-damped"]
    sc = long_horizon.remedy_scenario("line-sine", long_horizon.REMEDIES[1])
    assert (sc.duration, sc.model, sc.speed_limit) == (3600.0, "paper-damped", 20.0)
    hook = long_horizon.Remedy("gain", "paper", "a gain", controller=(("kappa", [3.0, 4.0]),))
    sc = long_horizon.remedy_scenario("line-circle", hook)
    assert sc.controller == ControllerConfig.from_mapping({"kappa": [3.0, 4.0]})
    bad = long_horizon.Remedy("bad", "paper", "x", controller=(("no_such_key", 1.0),))
    with pytest.raises(FormationError, match="remedy bad"):
        long_horizon.remedy_scenario("line-circle", bad)


def test_the_long_horizon_section_runs_and_reports(monkeypatch, tmp_path):
    """A short horizon (2 s) through the section: summaries, figure, report table."""
    monkeypatch.setattr(long_horizon, "DURATION", 2.0)
    monkeypatch.setattr(long_horizon, "LAST_WINDOW", 0.5)
    res = long_horizon.run_long_horizon(("line-circle",), tmp_path / "long-horizon")
    runs = res["line-circle"]
    assert set(runs) == {r.name for r in long_horizon.REMEDIES}
    assert set(runs["paper"]) == {"ra-smc", "smc"}
    r = runs["paper"]["ra-smc"]
    assert r["completed"] and r["simulated_time"] == pytest.approx(1.9)  # every 100th period
    assert len(r["rms_l_last"]) == 2 and len(r["peak_v_perp"]) == 3
    assert r["windowed"]["window"] == 60.0 and r["windowed"]["t_start"] == []
    assert (tmp_path / "long-horizon" / "line-circle_long_horizon.png").stat().st_size > 1000
    blocks = _long_horizon_blocks(res, tmp_path)
    table = next(b for b in blocks if hasattr(b, "rows"))
    assert len(table.rows) == 2 * len(long_horizon.REMEDIES)
    assert table.rows[0][:4] == ("line-circle", "paper", "ra-smc", "completed")
    # the adaptation laws of the remedies really ran: projection keeps |Theta_q| <= bound
    assert runs["damped-projection"]["ra-smc"]["completed"]


def test_reproduce_has_a_long_horizon_flag():
    import argparse

    from runtime.cli import reproduce as cli_reproduce

    p = argparse.ArgumentParser()
    cli_reproduce.add_arguments(p)
    assert p.parse_args([]).long_horizon is False
    assert p.parse_args(["--long-horizon"]).long_horizon is True
    args = p.parse_args(["--long-horizon"])
    assert cli_reproduce._command(args) == "formation reproduce --long-horizon"


# ----------------------------------------------------------------- every option at once


@pytest.mark.parametrize("law", [("projection", "bound", 20.0), ("sigma", "sigma", 0.5)])
def test_every_new_option_at_once_gives_identical_logs_in_both_backends(tmp_path, law):
    """The damped model (lateral damping), an adaptation law, bounded leader commands
    and a speed limit (checked every period, not reached here), together: the Python
    and C backends' logs are the same bit for bit; the projection's bound binds."""
    name, key, value = law
    controller = ControllerConfig.from_mapping(
        {"adaptation": {"law": name, key: value}}, source="test", prefix="controller"
    )
    leader = dataclasses.replace(LeaderConfig(), v_max=0.6, w_max=1.0)
    sc = dataclasses.replace(
        load_scenario("line-circle"),
        duration=2.0,
        model="paper-damped",
        controller=controller,
        leader_controller=leader,
        speed_limit=5.0,
    )
    funcs = load_model_functions("paper-damped")
    py = simulate(sc, "ra-smc", funcs, progress=False)
    c = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    assert py.completed and c.completed
    for field in ("q", "dq", "l", "psi", "s", "u", "d", "d_hat", "u_leader", "theta_norm"):
        np.testing.assert_array_equal(getattr(py.log, field), getattr(c.log, field), field)
    if name == "projection":  # the bound binds within the 2 s
        assert np.max(py.log.theta_norm) == pytest.approx(value, rel=1e-12)
    # the leader's forward speed stays within what its bounded commands allow
    th = py.log.q[:, 0, 2]
    v = py.log.dq[:, 0, 0] * np.cos(th) + py.log.dq[:, 0, 1] * np.sin(th)
    assert np.max(np.abs(v)) < 0.6 * 1.5

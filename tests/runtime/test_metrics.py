"""Metrics against hand-computed values; figures smoke test on a synthetic log."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from runtime.results import metrics
from runtime.team.log import SimulationLog


def synthetic_log(n_t=401, n_f=2, duration=4.0, variant="ra-smc", seed=0):
    """A :class:`SimulationLog`: a leader on a circle, followers at an offset."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n_t)
    n = n_f + 1
    q = np.zeros((n_t, n, 3))
    dq = np.zeros((n_t, n, 3))
    q[:, 0] = np.stack([0.5 * np.cos(t), 0.5 * np.sin(t), t + math.pi / 2], axis=-1)
    dq[:, 0] = np.stack([-0.5 * np.sin(t), 0.5 * np.cos(t), np.ones_like(t)], axis=-1)
    for k in range(1, n):
        rad = 0.5 - 0.13 * k
        q[:, k] = np.stack([rad * np.cos(t), rad * np.sin(t), t + math.pi / 2], axis=-1)
        q[0, k, :2] += 0.3 * k  # start away from the formation
        dq[:, k] = dq[:, 0] * rad / 0.5
    desired = np.array([[0.13 * (f + 1), math.pi / 2] for f in range(n_f)])
    decay = np.exp(-2 * t)[:, None]
    l = desired[:, 0] + 0.3 * decay
    psi = desired[:, 1] + 0.5 * decay
    s = np.stack([0.4 * decay * np.cos(5 * t)[:, None], 0.4 * decay * np.sin(5 * t)[:, None]], -1)
    s = np.broadcast_to(s, (n_t, n_f, 2)).copy()
    u = np.sign(s) + 0.1 * rng.normal(size=s.shape)
    d = np.stack([np.sin(2 * np.pi * t), np.cos(np.pi * t)], -1)[:, None, :].repeat(n_f, 1)
    d_hat = d * (1 - decay[..., None]) if variant != "smc" else np.zeros_like(d)
    return SimulationLog(
        t=t,
        robot_ids=np.arange(1, n + 1),
        q=q,
        dq=dq,
        follower_ids=np.arange(2, n + 1),
        leader_index=np.zeros(n_f, dtype=int),
        desired=desired,
        l=l,
        psi=psi,
        s=s,
        u=u,
        d=d,
        d_hat=d_hat,
        theta_norm=np.zeros((n_t, n_f, 2)),
        u_leader=np.zeros((n_t, 2)),
        controller=variant,
        scenario="synthetic",
        radius=0.05,
        delta=np.zeros((n, 2)),
    )


# ----------------------------------------------------------------- primitives


def test_window_mask():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert metrics.window_mask(t).tolist() == [False, False, True, True, True]
    assert metrics.window_mask(t, "all").all()
    assert metrics.window_mask(t + 10.0).tolist() == [False, False, True, True, True]
    with pytest.raises(ValueError):
        metrics.window_mask(t, "last-third")


def test_formation_error_wraps_psi():
    l = np.array([[0.5, 0.2]])
    psi = np.array([[-3.1, 0.1]])
    desired = np.array([[0.3, 3.1], [0.1, 0.0]])
    e = metrics.formation_error(l, psi, desired)
    np.testing.assert_allclose(e[0, 0], [0.2, 2 * math.pi - 6.2])
    np.testing.assert_allclose(e[0, 1], [0.1, 0.1])


def test_rms_iae_peak_by_hand():
    t = np.array([2.0, 3.0, 4.0])
    y = np.array([2.0, 3.0, 4.0])  # y = t
    # trapezoid of y^2: (4 + 9)/2 + (9 + 16)/2 = 19, over 2 s
    assert metrics.rms(t, y) == pytest.approx(math.sqrt(19 / 2))
    # trapezoid of |y|: 2.5 + 3.5 = 6
    assert metrics.iae(t, y) == pytest.approx(6.0)
    assert metrics.iae(t, -y) == pytest.approx(6.0)
    assert metrics.peak(np.array([1.0, -5.0, 3.0])) == 5.0
    # constant -> its magnitude; one sample -> its magnitude
    assert metrics.rms(t, np.full(3, -0.7)) == pytest.approx(0.7)
    assert metrics.rms(np.array([1.0]), np.array([-2.0])) == pytest.approx(2.0)
    # columns are independent
    np.testing.assert_allclose(
        metrics.rms(t, np.stack([y, 2 * y], -1)), np.array([1, 2]) * np.sqrt(9.5)
    )


def test_effort_and_chattering_by_hand():
    t = np.array([0.0, 0.5, 1.0])
    u = np.array([[1.0, 0.0], [-1.0, 2.0], [1.0, 2.0]])
    # |u|^2 = 1, 5, 5 -> trapezoid 0.5*(1+5)/2 + 0.5*(5+5)/2 = 1.5 + 2.5 = 4
    assert metrics.control_effort(t, u) == pytest.approx(4.0)
    # total variation: alpha 2 + 2 = 4, beta 2 + 0 = 2, per 1 s
    np.testing.assert_allclose(metrics.chattering_index(t, u), [4.0, 2.0])
    np.testing.assert_allclose(metrics.chattering_index(t[:1], u[:1]), [0.0, 0.0])


def test_compensation_ratio_by_hand():
    t = np.array([0.0, 1.0, 2.0])
    d = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    np.testing.assert_allclose(metrics.compensation_ratio(t, 0.5 * d, d)[0], 0.5)
    assert metrics.compensation_ratio(t, d, d)[0] == 0.0
    assert metrics.compensation_ratio(t, np.zeros_like(d), d)[0] == 1.0
    assert np.isnan(metrics.compensation_ratio(t, d, d)[1])  # rms(d) = 0


# ----------------------------------------------------------------- on a log


def test_follower_metrics_by_hand_on_a_simple_log():
    # two samples per half: t = 0, 1, 2, 3, 4; errors constant in the second half
    t = np.arange(5.0)
    log = dataclasses.replace(
        synthetic_log(n_t=5, n_f=1, duration=4.0),
        l=np.array([[1.0], [1.0], [0.23], [0.03], [0.23]]),  # l^d = 0.13
        psi=np.full((5, 1), math.pi / 2 - 0.2),
        u=np.array([[[9.0, 9.0]], [[1.0, 0.0]], [[1.0, 0.0]], [[-1.0, 0.0]], [[1.0, 0.0]]]),
        d=np.ones((5, 1, 2)),
        d_hat=np.full((5, 1, 2), 0.75),
    )
    m = metrics.follower_metrics(log)
    # second half: t = 2, 3, 4; e_l = 0.1, -0.1, 0.1 -> e^2 = 0.01 -> rms 0.1
    assert m["rms_l"][0] == pytest.approx(0.1)
    assert m["iae_l"][0] == pytest.approx(0.2)
    assert m["peak_l"][0] == pytest.approx(0.1)
    assert m["peak_l_all"][0] == pytest.approx(0.87)
    assert m["rms_psi"][0] == pytest.approx(0.2)
    assert m["peak_psi"][0] == pytest.approx(0.2)
    # effort over the whole run: |u|^2 = 162, 1, 1, 1, 1 -> 81.5 + 1 + 1 + 1 = 84.5
    assert m["effort"][0] == pytest.approx(84.5)
    assert m["rms_u"][0] == pytest.approx(math.sqrt(84.5 / 4))
    # chattering in the second half: alpha 2 + 2 = 4 over 2 s
    assert m["chatter_alpha"][0] == pytest.approx(2.0)
    assert m["chatter_beta"][0] == 0.0
    assert m["d_ratio_1"][0] == pytest.approx(0.25) and m["d_ratio_2"][0] == pytest.approx(0.25)
    assert t.tolist() == log.t.tolist()


def test_metrics_table_compares_controllers():
    logs = {"ra-smc": synthetic_log(), "smc": synthetic_log(variant="smc")}
    rows = metrics.metrics_table(logs)
    assert [(r["controller"], r["follower"]) for r in rows] == [
        ("ra-smc", 2),
        ("ra-smc", 3),
        ("smc", 2),
        ("smc", 3),
    ]
    smc = [r for r in rows if r["controller"] == "smc"]
    assert all(r["d_ratio_1"] == pytest.approx(1.0) for r in smc)
    ra = [r for r in rows if r["controller"] == "ra-smc"]
    assert all(r["d_ratio_1"] < 0.1 for r in ra)


# ----------------------------------------------------------------- figures (smoke)


def test_figures_render_and_are_deterministic(tmp_path):
    from runtime.results import figures

    logs = {"ra-smc": synthetic_log(), "smc": synthetic_log(variant="smc", seed=1)}
    paths = figures.render_all(logs, tmp_path / "a", prefix="synthetic")
    names = sorted(p.name for p in paths)
    assert names == sorted(
        f"synthetic_{n}.png"
        for n in (
            "trajectory",
            "formation_shape",
            "formation_states",
            "controls",
            "sliding_surfaces",
            "compensator",
        )
    )
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
        assert b"Software" not in data and b"matplotlib" not in data.lower()
    again = figures.render_all(logs, tmp_path / "b", prefix="synthetic")
    for p, q in zip(sorted(paths), sorted(again), strict=True):
        assert p.read_bytes() == q.read_bytes(), p.name


def test_each_figure_function(tmp_path):
    from runtime.results import figures

    log = synthetic_log(n_f=4)
    out = [
        figures.trajectory_figure(log, tmp_path / "traj.png", snapshots=4, title="five robots"),
        figures.formation_states_figure({"ra-smc": log}, tmp_path / "states.png"),
        figures.controls_figure({"ra-smc": log}, tmp_path / "controls.png"),
        figures.sliding_surfaces_figure({"ra-smc": log}, tmp_path / "s.png"),
        figures.compensator_figure(log, tmp_path / "d.png"),
        figures.formation_shape_figure(log, tmp_path / "shape.png"),
    ]
    for p in out:
        assert p.is_file() and p.stat().st_size > 5000
    # the log's radius sizes the robots' discs: another radius, another picture
    big = figures.trajectory_figure(
        dataclasses.replace(log, radius=0.2),
        tmp_path / "big.png",
        snapshots=4,
        title="five robots",
    )
    assert big.read_bytes() != out[0].read_bytes()
    again = figures.trajectory_figure(log, tmp_path / "again.png", snapshots=4, title="five robots")
    assert again.read_bytes() == out[0].read_bytes()

"""Sensing noise, the communication link and actuator limits (runtime/scenario/imperfections.py).

Each setting changes what it should and nothing else: a delay of k periods shows each
follower its leader's state of k periods before, exactly; a lost message leaves the
follower holding the last one it received; the plant never applies an input beyond
its bound; the noise has the stated spread and comes from the documented streams of the
scenario's seed. The checks read the log alone (true states, what was seen) and
regenerate the random numbers with NumPy from the documented seeding, not through the
module that draws them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from runtime.base.errors import FormationError, InputFileError
from runtime.cli import main
from runtime.results.metrics import follower_metrics
from runtime.scenario import imperfections as imp
from runtime.scenario.spec import SCENARIO_DIR, load_scenario, parse_scenario
from runtime.sim.simulate import simulate
from runtime.team.stops import CLOSE, SEEN_CLOSE, first_bad

T = 1e-3


def _base(duration: float = 0.3):
    return dataclasses.replace(load_scenario("line-circle"), duration=duration)


def _with(extra: str, duration: float = 0.3):
    text = (SCENARIO_DIR / "line-circle.toml").read_text() + "\n" + extra
    return dataclasses.replace(parse_scenario(text, "degraded.toml"), duration=duration)


@pytest.mark.parametrize("k", [1, 7])
def test_a_delay_of_k_periods_shifts_what_the_follower_sees_by_k(paper_functions, k):
    sc = _with(f"[communication]\ndelay = {k * T!r}\n")
    assert sc.delays() == (k, k)
    run = simulate(sc, "ra-smc", paper_functions, progress=False)
    log = run.log
    lead = log.states[:, 0]  # the leader's true state
    for f in range(log.n_followers):
        seen = log.leader_seen[:, f]
        assert np.array_equal(seen[k:, :6], lead[:-k])  # period n sees period n - k
        assert np.array_equal(seen[:k, :6], np.repeat(lead[:1], k, axis=0))  # the start
        # U_prev of period n - k: the input the leader's plant got in period n - k - 1
        assert np.array_equal(seen[k + 1 :, 6:], log.u_plant[: -k - 1, 0])
        assert not seen[: k + 1, 6:].any()
        assert np.array_equal(log.x_seen[:, f], log.states[:, f + 1])  # no noise
    assert not np.array_equal(log.l_seen, log.l)  # the controllers computed from the past
    ideal = simulate(_base(), "ra-smc", paper_functions, progress=False)
    assert np.array_equal(ideal.log.u[0], log.u[0])  # period 0 sees period 0 either way
    assert not np.array_equal(ideal.log.q, log.q)


def _documented_losses(seed: int, robot: int, p: float, n: int) -> np.ndarray:
    """``default_rng([seed, robot, 2, b]).random(4096) < p`` block by block (the module
    docstring's seeding), for periods 0 .. n - 1."""
    blocks = [
        np.random.default_rng([seed, robot, 2, b]).random(imp.BLOCK) < p
        for b in range(-(-n // imp.BLOCK))
    ]
    return np.concatenate(blocks)[:n]


def test_a_lost_message_leaves_the_last_one_received(paper_functions):
    sc = _with("[communication]\nloss = 0.3\n", duration=0.4)
    log = simulate(sc, "ra-smc", paper_functions, progress=False).log
    lead = log.states[:, 0]
    for f, fid in enumerate(log.follower_ids.tolist()):
        lost = _documented_losses(sc.delta.seed, fid, 0.3, log.n_samples)
        seen = log.leader_seen[:, f, :6]
        arrived = ~lost
        assert np.array_equal(seen[arrived], lead[arrived])  # this period's message
        held = np.flatnonzero(lost[1:]) + 1
        assert np.array_equal(seen[held], seen[held - 1])  # the last one received
        assert not np.array_equal(seen[held], lead[held])
        if lost[0]:
            assert np.array_equal(seen[0], lead[0])  # the initial state is known
        assert np.array_equal(log.lost[:, f], np.cumsum(lost))
        assert 0.2 < lost.mean() < 0.4
        assert follower_metrics(log)["lost_messages"][f] == lost.sum()
    # the other follower's link draws its own losses
    a, b = (_documented_losses(sc.delta.seed, n, 0.3, 400) for n in (2, 3))
    assert not np.array_equal(a, b)


def test_the_plant_never_applies_more_than_the_limit(paper_functions):
    alpha, beta = 5.0, 100.0
    sc = _with(f"[actuators]\nlimit = [{alpha}, {beta}]\n", duration=0.5)
    log = simulate(sc, "ra-smc", paper_functions, progress=False).log
    assert np.abs(log.u_plant[..., 0]).max() <= alpha
    assert np.abs(log.u_plant[..., 1]).max() <= beta
    commanded = np.concatenate([log.u_leader[:, None], log.u], axis=1)
    bound = np.array([alpha, beta])
    np.testing.assert_array_equal(log.u_plant, np.clip(commanded, -bound, bound))
    clipped = np.any(np.abs(commanded) > bound, axis=2)
    np.testing.assert_array_equal(log.at_limit, clipped.astype(float))
    assert clipped[:, 1:].any() and not clipped.all()  # the bounds bind, not always
    assert np.array_equal(log.x_seen, log.states[:, 1:])  # the controllers saw the truth
    time_at = follower_metrics(log)["time_at_limit"]
    np.testing.assert_allclose(time_at, clipped[:, 1:].sum(axis=0) * T, rtol=1e-12)


def test_a_follower_overrides_the_limit_of_the_team(paper_functions):
    extra = "[actuators]\nlimit = [0.5, 3.0]\n"
    text = (
        (SCENARIO_DIR / "line-circle.toml")
        .read_text()
        .replace("paper_x0 = [0.707", "actuators = { limit = [1e6, 1e6] }\npaper_x0 = [0.707")
    )
    sc = dataclasses.replace(parse_scenario(text + extra, "x.toml"), duration=0.3)
    assert [a.limit for a in sc.actuators()] == [(0.5, 3.0), (0.5, 3.0), (1e6, 1e6)]
    log = simulate(sc, "smc", paper_functions, progress=False).log
    assert log.at_limit[:, 1].any() and not log.at_limit[:, 2].any()


def test_the_noise_has_its_spread_and_its_documented_stream(paper_functions):
    std = {"position": 0.002, "angle": 0.005, "rate": 0.01}
    sc = _with("[sensing]\nnoise = { position = 0.002, angle = 0.005, rate = 0.01 }\n", 0.5)
    log = simulate(sc, "smc", paper_functions, progress=False).log
    want = np.array([std["position"]] * 2 + [std["angle"]] + [std["rate"]] * 3)
    for f, fid in enumerate(log.follower_ids.tolist()):
        e = log.x_seen[:, f] - log.states[:, f + 1]
        z = np.random.default_rng([sc.delta.seed, fid, 1, 0]).standard_normal((imp.BLOCK, 6))
        np.testing.assert_allclose(e, want * z[: log.n_samples], rtol=1e-6, atol=1e-15)
        assert np.all(np.abs(e.std(axis=0) / want - 1) < 0.15)
    # the leader's message carries the leader's own measured state
    z1 = np.random.default_rng([sc.delta.seed, 1, 1, 0]).standard_normal((imp.BLOCK, 6))
    e1 = log.leader_seen[:, 0, :6] - log.states[:, 0]
    np.testing.assert_allclose(e1, want * z1[: log.n_samples], rtol=1e-6, atol=1e-15)
    assert np.array_equal(log.leader_seen[:, 0], log.leader_seen[:, 1])  # one message
    assert not np.array_equal(log.l_seen, log.l)
    # deterministic from the seed, another seed another noise
    again = simulate(sc, "smc", paper_functions, progress=False).log
    assert np.array_equal(again.x_seen, log.x_seen)
    other = dataclasses.replace(sc, delta=dataclasses.replace(sc.delta, seed=2))
    assert not np.array_equal(
        simulate(other, "smc", paper_functions, progress=False).log.x_seen, log.x_seen
    )


def test_the_streams_do_not_depend_on_the_windows():
    spec = (imp.SensingSpec(0.1, 0.2, 0.3), imp.SensingSpec())
    whole = imp.sensing_noise(5, (1, 4), spec, 0, 9000)
    parts = [imp.sensing_noise(5, (1, 4), spec, a, b - a) for a, b in
             ((0, 13), (13, 4096), (4096, 4100), (4100, 9000))]  # fmt: skip
    assert np.array_equal(np.concatenate(parts), whole)
    assert np.all(np.signbit(whole[:, 1])) and not whole[:, 1].any()  # -0.0: no noise
    links = (imp.CommunicationSpec(0.003, 0.2),)
    whole = imp.arrivals(5, (2,), links, (3,), 0, 5000)
    parts = [
        imp.arrivals(5, (2,), links, (3,), a, b - a) for a, b in ((0, 2), (2, 4095), (4095, 5000))
    ]
    assert np.array_equal(np.concatenate(parts), whole)
    assert not whole[:3].any()  # nothing arrives before the delay
    lost = _documented_losses(5, 2, 0.2, 5000)
    assert np.array_equal(whole[3:, 0], ~lost[:-3])


def test_the_stop_checks_use_the_true_l():
    """l <= r is a stop whatever the follower sees; seeing l <= r is its own stop."""
    K = 4
    rows = {
        "l": np.full((2, K), 0.2),
        "l_seen": np.full((2, K), 0.2),
        "X_log": np.zeros((18, K)),
        "u": np.zeros((4, K)),
    }
    rows["l_seen"][1, 2] = 0.04  # follower 1 sees l <= r at period 2
    assert first_bad(rows, 0.05) == (2, SEEN_CLOSE, 1)
    rows["l"][0, 2] = 0.049  # follower 0 is really there in the same period: that wins
    assert first_bad(rows, 0.05) == (2, CLOSE, 0)
    rows["l"][0, 2] = 0.2
    rows["l"][1, 3] = 0.01  # and a true l <= r the controller does not see
    rows["l_seen"][1, 2] = 0.2
    assert first_bad(rows, 0.05) == (3, CLOSE, 1)


MALFORMED = [
    ("[sensing]\nnoise = 0.1\n", "sensing.noise", "expected a table"),
    ("[sensing]\nnoise = { position = -1.0 }\n", "sensing.noise.position", ">= 0"),
    ("[sensing]\nnoise = { speed = 1.0 }\n", "sensing.noise.speed", "unknown key"),
    ("[sensing]\nstd = 1.0\n", "sensing.std", "unknown key"),
    ("[communication]\ndelay = 0.0015\n", "communication.delay", "whole number of controller"),
    ("[communication]\ndelay = -0.001\n", "communication.delay", ">= 0"),
    ("[communication]\nloss = 1.0\n", "communication.loss", "below 1"),
    ('[communication]\nloss = "often"\n', "communication.loss", "expected a number"),
    ("[actuators]\nlimit = 2.0\n", "actuators.limit", "[alpha_max, beta_max]"),
    ("[actuators]\nlimit = [2.0, 0.0]\n", "actuators.limit[1]", "> 0"),
    ("[actuators]\nlimits = [2.0, 1.0]\n", "actuators.limits", "unknown key"),
    ("sensing = 3\n", "sensing", "expected a table"),
]


@pytest.mark.parametrize(("extra", "key", "problem"), MALFORMED, ids=[m[1] for m in MALFORMED])
def test_malformed_tables_name_the_key_and_the_file(tmp_path, capsys, extra, key, problem):
    text = (SCENARIO_DIR / "line-circle.toml").read_text()
    head, tables = text.split("[leader]", 1)
    if not extra.startswith("["):
        text = head + extra + "[leader]" + tables
    else:
        text = text + "\n" + extra
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputFileError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: key '{key}'") and problem in str(err.value)
    rc = main(["simulate", str(path), "--no-figures", "--out", str(tmp_path / "out")])
    out = capsys.readouterr().err.strip()
    assert rc == 2 and out.count("\n") == 0 and key in out and str(path) in out


def test_a_followers_table_is_checked_too(tmp_path):
    text = (
        (SCENARIO_DIR / "line-circle.toml")
        .read_text()
        .replace("paper_x0 = [0.707", "communication = { delay = 0.0005 }\npaper_x0 = [0.707")
    )
    with pytest.raises(InputFileError, match=r"followers\[1\]\.communication\.delay"):
        parse_scenario(text, "f.toml")


def test_the_shipped_degraded_scenario_is_line_circle_with_the_three_tables():
    sc, base = load_scenario("line-circle-degraded"), load_scenario("line-circle")
    ideal = sc.with_imperfections(imp.SensingSpec(), imp.CommunicationSpec(), imp.ActuatorSpec())
    assert dataclasses.replace(ideal, name=base.name, title=base.title, source=base.source) == base
    assert set(sc.sensing()) == {imp.SensingSpec(0.002, 0.005, 0.01)}
    assert set(sc.communication()) == {imp.CommunicationSpec(0.02, 0.1)}
    assert set(sc.actuators()) == {imp.ActuatorSpec((2.0, 20.0))}
    assert sc.delays() == (20, 20) and not sc.ideal and base.ideal
    with pytest.raises(FormationError, match="whole number"):
        base.with_imperfections(communication=imp.CommunicationSpec(0.0015))
    assert math.isinf(base.actuators()[0].limit[0])

"""The C backend with noise, a delayed and lossy link and input bounds: the Python
backend's logs bit for bit, with every setting on at once, per-follower overrides, a
chain of followers, and the same stops (the true l, and a controller seeing l <= r)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from runtime.scenario.spec import load_scenario, parse_scenario
from runtime.sim import csim
from runtime.sim.simulate import simulate
from runtime.team.stops import SEEN_CLOSE
from tests.c.test_run_parameters import CHAIN


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("FORMATION_CACHE", str(tmp_path_factory.mktemp("formation-cache")))
    mp.setattr(csim, "_loaded", {})
    yield
    mp.undo()


def _identical(a, b) -> None:
    fa, fb = a.log.arrays(), b.log.arrays()
    assert fa.keys() == fb.keys()
    for k, x in fa.items():
        if np.asarray(x).dtype.kind == "f":
            assert np.array_equal(x, fb[k], equal_nan=True), k
        else:
            assert np.array_equal(x, fb[k]), k
    assert a.stop == b.stop


def test_every_setting_on_gives_the_same_bits(paper_functions):
    """line-circle-degraded: ra-smc until its controller for follower 3 sees l <= r
    (2.197 s), smc and ra-smc-ff (which feeds forward the leader's input received with
    its state, delayed and held with it) over 1 s."""
    sc = load_scenario("line-circle-degraded")
    for variant, duration in (("ra-smc", 2.5), ("smc", 1.0), ("ra-smc-ff", 1.0)):
        run = dataclasses.replace(sc, duration=duration)
        py = simulate(run, variant, paper_functions, progress=False)
        c = simulate(run, variant, paper_functions, progress=False, backend="c")
        _identical(py, c)
        log = c.log
        assert log.lost[-1].min() > 0 and log.at_limit[:, 1:].any()
        assert not np.array_equal(log.x_seen, log.states[:, 1:])
        if variant == "ra-smc":
            assert c.stop is not None and "saw l =" in c.stop.reason and c.stop.follower == 3
            assert 2.0 < c.stop.time < 2.5
        elif variant == "smc":
            assert c.stop is None
        assert np.abs(log.leader_seen[:, :, 6:]).max() > 0.1  # u_i over the link


def test_overrides_per_follower_on_a_chain(paper_functions):
    """Follower 2: delay 3 periods and losses; 5: an ideal link; 4: delay 1 period;
    noise on the leader and on follower 5 only; a bound on follower 4 alone."""
    text = CHAIN.replace(
        "desired = [0.2, {pi = 0.75}]",
        "desired = [0.2, {pi = 0.75}]\ncommunication = { delay = 0.003, loss = 0.2 }",
    )
    text = text.replace(
        "leader = 2\n", "leader = 2\nsensing = { noise = { position = 1e-3, rate = 5e-3 } }\n"
    )
    text = text.replace(
        "leader = 5\n",
        "leader = 5\ncommunication = { delay = 0.001 }\nactuators = { limit = [3.0, 30.0] }\n",
    )
    text = text.replace(
        "disturbance = {amplitude = [0.1",
        "sensing = { noise = { angle = 2e-3 } }\ndisturbance = {amplitude = [0.1",
    )
    sc = dataclasses.replace(parse_scenario(text, "chain.toml"), duration=0.5)
    assert sc.delays() == (3, 0, 1)
    assert [c.ideal for c in sc.communication()] == [False, True, False]
    for variant in ("ra-smc-sat", "ra-smc"):
        py = simulate(sc, variant, paper_functions, progress=False)
        c = simulate(sc, variant, paper_functions, progress=False, backend="c")
        _identical(py, c)
    log = c.log
    assert log.at_limit[:, 3].any() and not log.at_limit[:, :3].any()
    assert np.array_equal(log.x_seen[:, 0], log.states[:, 1])  # follower 2: no noise
    assert not np.array_equal(log.x_seen[:, 1], log.states[:, 2])  # follower 5: noise


def test_a_true_close_stop_under_a_delay(paper_functions, tmp_path):
    """The sole SMC undershoots l^d = 0.052 m through l = r; with a delayed link the
    stop is still the true l's, in both backends."""
    text = (
        'name = "singular"\nduration = 3.0\n[leader]\npose = [0.0, 0.0, 0.0]\nv = 0.0\n'
        "w = 0.0\n[[followers]]\nid = 7\npose = [0.3, 0.0, 3.14159]\ndesired = [0.052, 0.5]\n"
        "[communication]\ndelay = 0.002\n"
    )
    sc = parse_scenario(text, "singular.toml")
    py = simulate(sc, "smc", paper_functions, progress=False)
    c = simulate(sc, "smc", paper_functions, progress=False, backend="c")
    _identical(py, c)
    assert c.stop is not None and "G is singular" in c.stop.reason and c.stop.follower == 7
    assert c.stop.reason != SEEN_CLOSE

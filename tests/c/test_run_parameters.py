"""A run's values are parameters of the C backend's library, and the defaults are unchanged.

Everything that varies between runs of one team (Delta of eq. 30, the disturbances of
eq. 31, the gains and memberships of eq. 12-21, the desired states, the radius, the
initial poses, the duration) reaches the library at run time, so a seed sweep compiles
once; and making them parameters changed no bit of the paper's runs: the logs of both
backends hash as those of the implementation that compiled them in (recorded below
from it, 0.5 s of each case, with the FIS input that implementation had: the wrapped
psi, ``[fuzzy] psi_input = "wrapped"``).
"""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

from runtime.scenario.spec import load_scenario, parse_scenario
from runtime.sim import csim
from runtime.sim.simulate import simulate, with_overrides
from runtime.team.log import SimulationLog

#: A chain of three followers (5 follows 2, 4 follows 5) with other gains, the sigma law,
#: a fixed Delta, a follower without disturbance and a varying leader reference.
CHAIN = """
name = "chain-sigma"
duration = 2.0
[leader]
pose = [0.0, 0.0, 0.0]
v = {offset = 0.3, amplitude = 0.1, omega = 2.0}
w = 0.4
disturbance = {amplitude = [0.1, 0.2, 0.3], omega = 3.0, phase = 0.5}
[[followers]]
id = 2
pose = [-0.3, 0.1, 0.1]
desired = [0.2, {pi = 0.75}]
[[followers]]
id = 5
pose = [-0.6, 0.0, -0.2]
desired = [0.25, {pi = 1.0}]
leader = 2
delta = [0.05, -0.1]
disturbance = {amplitude = 0.0}
[[followers]]
id = 4
pose = [-0.4, -0.4, 0.3]
desired = [0.3, {pi = -0.6}]
leader = 5
[controller]
lambda = [2.0, 1.5]
kappa = [4.0, 12.0]
eta = 0.3
gamma = [1e-4, 2e-4]
[controller.adaptation]
law = "sigma"
sigma = 0.5
[delta]
low = -0.2
high = 0.1
seed = 7
[leader_controller]
k0 = 3.0
"""
#: 3 levels per input (81 rules), T = 2 dt, no disturbance, the projection law.
K3 = """
name = "k3-proj"
duration = 2.0
controller_period = 2e-3
dt = 1e-3
[leader]
pose = [0.5, 0.0, {pi = 0.5}]
v = 0.5
w = 1.0
[[followers]]
id = 2
pose = [0.8, -0.4, 0.0]
desired = [0.13, {pi = 0.5}]
[[followers]]
id = 3
pose = [1.0, 0.5, {pi = 1.0}]
desired = [0.26, {pi = 0.5}]
[disturbance.leader]
amplitude = 0.0
omega = 0.0
[disturbance.follower]
amplitude = 0.0
omega = 0.0
[fuzzy]
centres = [-1.0, 0.0, 1.0]
widths = 0.7
[controller]
boundary = 0.1
[controller.adaptation]
law = "projection"
bound = 50.0
"""
#: The fields the earlier logs had; their hash (:func:`digest`) per case.
FIELDS = ("t", "q", "dq", "l", "psi", "s", "u", "d", "d_hat", "theta_norm", "u_leader", "delta")
#: ``digest`` of the 0.5 s logs written by the implementation with the values compiled in
#: (regenerated when the memberships of equally spaced centres became a recurrence,
#: runtime.control.fuzzy._spaced_exponentials: the logs moved by at most 7e-14 relative; and when
#: ||Theta_q|| came to be summed in lanes, runtime.team.layout.theta_norm_function: theta_norm
#: moved by at most 1.7e-15 relative, every other field kept its bits).
BEFORE = {
    ("line-circle", "ra-smc", "python"): "2eeb723e0703ab41ffab39744ba1f1fb",
    ("line-circle", "smc", "python"): "9cebb47e9e6271a6898a1ee37c665da4",
    ("line-circle", "ra-smc-sat", "python"): "5733395d67d0860462b17817fb3c693c",
    ("line-circle", "ra-smc", "c"): "2eeb723e0703ab41ffab39744ba1f1fb",
    ("chain-sigma", "ra-smc", "python"): "f8233b15b9f6f3223f2615976a350a62",
    ("chain-sigma", "ra-smc", "c"): "f8233b15b9f6f3223f2615976a350a62",
    ("k3-proj", "ra-smc-sat", "python"): "88ec7e4d3cabf42b57de5d69c7acb29c",
}


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    folder = tmp_path_factory.mktemp("formation-cache")
    mp.setenv("FORMATION_CACHE", str(folder))
    mp.setattr(csim, "_loaded", {})
    yield folder
    mp.undo()


def digest(log: SimulationLog) -> str:
    """SHA-256 (32 hex digits) of the :data:`FIELDS` of ``log``, bit for bit."""
    h = hashlib.sha256()
    for k in FIELDS:
        a = np.ascontiguousarray(getattr(log, k), dtype=np.float64)
        h.update(k.encode() + b"\0" + repr(a.shape).encode() + a.tobytes())
    return h.hexdigest()[:32]


def _scenario(name: str):
    """The case's scenario over 0.5 s with the FIS input of those logs (wrapped psi)."""
    text = {"chain-sigma": CHAIN, "k3-proj": K3}
    sc = parse_scenario(text[name], f"{name}.toml") if name in text else load_scenario(name)
    fuzzy = dataclasses.replace(sc.fuzzy, psi_input="wrapped")
    return dataclasses.replace(sc, duration=0.5, fuzzy=fuzzy)


@pytest.mark.parametrize(("name", "variant", "backend"), sorted(BEFORE))
def test_the_defaults_reproduce_the_earlier_logs_bit_for_bit(funcs, name, variant, backend):
    run = simulate(_scenario(name), variant, funcs, progress=False, backend=backend)
    assert run.completed and run.log.n_samples == (250 if name == "k3-proj" else 500)
    assert digest(run.log) == BEFORE[(name, variant, backend)]
    # under the ideal conditions what the controllers saw is the truth
    log = run.log
    assert np.array_equal(log.l_seen, log.l) and np.array_equal(log.psi_seen, log.psi)
    assert np.array_equal(log.x_seen, log.states[:, 1:])
    assert not log.at_limit.any() and not log.lost.any()


@pytest.fixture(scope="module")
def funcs(paper_functions):
    return paper_functions


def test_a_seed_sweep_compiles_one_library(funcs, tmp_path, monkeypatch):
    """Seeds 0..3 (other Delta each) and other gains, radius and desired states, from an
    empty cache: one cache entry, and every run is the Python backend's bit for bit."""
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(csim, "_loaded", {})
    base = dataclasses.replace(load_scenario("line-circle"), duration=0.05)
    deltas = set()
    for seed in range(4):
        sc = with_overrides(base, seed=seed)
        c = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
        py = simulate(sc, "ra-smc", funcs, progress=False)
        for k in ("q", "dq", "l", "s", "u", "d", "d_hat", "theta_norm"):
            assert np.array_equal(getattr(c.log, k), getattr(py.log, k)), k
        deltas.add(c.delta.tobytes())
    gains = dataclasses.replace(base.controller, lam=(1.5, 2.5), gamma=(1e-4, 1e-4))
    first = base.followers[0]
    moved = dataclasses.replace(first, desired=(0.2, 1.0), pose=(0.9, -0.3, 0.2))
    other = dataclasses.replace(
        base, radius=0.045, controller=gains, followers=(moved, *base.followers[1:])
    )
    c = simulate(other, "ra-smc-sat", funcs, progress=False, backend="c")
    py = simulate(other, "ra-smc-sat", funcs, progress=False)
    assert np.array_equal(c.log.u, py.log.u) and np.array_equal(c.log.q, py.log.q)
    assert len(deltas) == 4
    assert len(list((tmp_path / "cache").iterdir())) == 1

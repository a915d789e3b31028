"""What the Python backend's step computes, and its size: the vector forms of eq. 13, 21 and
of ||Theta_q|| give the very bits of the scalar ones; the channels the chunk and NumPy add
(runtime.sim.channels) equal those the full step computes; the step with every option off
stays within its budget of SX instructions."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from runtime.control.law import follower_step_function, group_step_function
from runtime.control.sliding_mode import ControllerConfig
from runtime.model.loader import load_model
from runtime.scenario.spec import load_scenario
from runtime.sim import plan as plan_module
from runtime.sim.channels import vm_channels
from runtime.sim.plan import make_plan
from runtime.sim.run import execute
from runtime.team.layout import theta_norm_function, theta_norms
from runtime.team.log import LOG_NAMES

#: SX instructions of the paper's team step at 84a7eec (line-circle, ra-smc, expanded:
#: ``team_step_function(...).expand().n_instructions()`` of that commit).
STEP_84A7EEC = 17387


@pytest.mark.parametrize("m", [1, 2, 5, 16, 17, 32, 47, 81, 625])
def test_the_vector_norms_are_the_lane_sums_bit_for_bit(m):
    rng = np.random.default_rng(m)
    scalar = theta_norm_function(m)
    theta = ca.MX.sym("theta", m, 3)
    vector = ca.Function("norms", [theta], [theta_norms(theta)])
    for scale in (1e-3, 1.0, 1e3, 1e-170, 1e160):
        cols = rng.normal(size=(m, 3, 4)) * scale
        cols[0, 0, 0] = 0.0
        cols[-1, 1, 1] = np.inf
        if m > 1:
            cols[1, 2, 2] = np.nan
        expected = np.array([[float(scalar(cols[:, c, k])) for k in range(4)] for c in range(3)])
        got = np.hstack([np.array(vector(cols[:, :, k])).T for k in range(4)])
        assert got.tobytes() == expected.tobytes()


def _law_cases():
    lpsi = load_scenario("line-circle")
    sigma = ControllerConfig(adaptation="sigma", sigma=0.5)
    for variant in ("ra-smc", "smc", "ra-smc-sat", "ra-smc-ff"):
        yield "paper", lpsi.fuzzy, ControllerConfig(variant=variant)
    yield "paper", lpsi.fuzzy, sigma
    ll = load_scenario("ll-triangle")
    yield ll.model_ll, ll.fuzzy_ll, ControllerConfig()
    yield "kinematic", lpsi.fuzzy, ControllerConfig()


@pytest.mark.parametrize("model, fuzzy_cfg, cfg", list(_law_cases()))
def test_the_group_law_is_the_mapped_law_bit_for_bit(model, fuzzy_cfg, cfg):
    """eq. 16-21 for three followers in one Function: the numbers of the per-follower law,
    mapped, on random states and Theta (one with a follower at rest on its reference)."""
    funcs = load_model(model).functions
    T, n = 1e-3, 3
    group = group_step_function(funcs, T, cfg, fuzzy_cfg, n)
    mapped = follower_step_function(funcs, T, cfg, fuzzy_cfg).map(n)
    rng = np.random.default_rng(7)
    for trial in range(20):
        args = []
        for i in range(group.n_in()):
            shape = group.size_in(i)
            args.append(rng.normal(scale=0.5, size=shape))
        args[5] = args[5] * 0.1 * (trial % 4 != 0)  # Theta, zero in every fourth trial
        args[6] = np.full(group.size_in(6), 0.05)  # r
        got, want = group(*args), mapped(*args)
        for a, b in zip(got, want, strict=True):
            assert np.array(a).tobytes() == np.array(b).tobytes()


def _full_channels(monkeypatch):
    monkeypatch.setattr(plan_module.RunPlan, "channels", property(lambda self: LOG_NAMES))


@pytest.mark.parametrize("name", ["line-circle", "line-circle-degraded", "ll-triangle"])
def test_the_derived_channels_are_those_the_full_step_computes(name, monkeypatch):
    """The log of a run whose step leaves channels to NumPy, against the log of the step that
    computes every one of them (0.3 s)."""
    sc = dataclasses.replace(load_scenario(name), duration=0.3)
    derived = execute(make_plan(sc, "ra-smc", chunk=40), progress=False).log
    _full_channels(monkeypatch)
    full = execute(make_plan(sc, "ra-smc", chunk=40), progress=False).log
    for field in dataclasses.fields(full):
        a, b = getattr(derived, field.name), getattr(full, field.name)
        if isinstance(b, np.ndarray):
            assert a.tobytes() == b.tobytes(), field.name


def test_the_step_of_a_plan_with_every_option_off_is_within_its_budget():
    """line-circle (ideal sensing and links, no limits, eq. 21 as the paper has it): the step
    the Python backend builds computes neither ||Theta_q|| nor the channels NumPy derives,
    and is no larger than the paper's step of 84a7eec (which logged no ||Theta_q||); the step
    with every log channel is larger by their cost."""
    plan = make_plan(load_scenario("line-circle"), "ra-smc")
    assert plan.channels == vm_channels(plan.layout, limited=False)
    assert "theta_norm" not in plan.channels and "l_seen" not in plan.channels
    small = plan.step(channels=plan.channels).expand().n_instructions()
    full = plan.step().expand().n_instructions()
    assert small <= STEP_84A7EEC
    assert (
        full - small >= 4 * plan.layout.n_followers * plan.layout.n_rules
    )  # the squares and sums of the norms

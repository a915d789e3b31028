"""The team plant and the log's ||Theta_q||: the SX expansion of a small team's plant
gives the MX Function's numbers bit for bit; the plant is built once per process for
the draws of a campaign; the lane-wise sum of squares is the documented order and the
Euclidean norm to rounding."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from runtime.model.functions import load_model_functions
from runtime.scenario.spec import load_scenario
from runtime.sim import simulate as sim
from runtime.team import step
from runtime.team.layout import NORM_LANES, robot_parameters, team_layout, theta_norm_function
from runtime.team.step import EXPAND_ROBOTS, team_plant_function


def _lanes(col: list[float]) -> float:
    """The documented order, written out: lane k sums rules k, k + L, ... ascending."""
    lanes: list[float] = []
    for i, v in enumerate(col):
        if i < NORM_LANES:
            lanes.append(v * v)
        else:
            lanes[i % NORM_LANES] = lanes[i % NORM_LANES] + v * v
    acc = lanes[0]
    for lane in lanes[1:]:
        acc = acc + lane
    return math.sqrt(acc)


@pytest.mark.parametrize("m", [1, 5, NORM_LANES, NORM_LANES + 1, 81, 625])
def test_theta_norm_is_the_lane_sum_and_the_euclidean_norm(m):
    rng = np.random.default_rng(m)
    fn = theta_norm_function(m)
    for scale in (1e-3, 1.0, 1e3):
        col = rng.normal(size=m) * scale
        got = float(fn(col))
        assert got == _lanes(col.tolist())  # the very bits of the documented order
        assert got == pytest.approx(float(np.linalg.norm(col)), rel=1e-14)


@pytest.mark.parametrize("model", ["paper", "paper-damped"])
def test_the_expanded_plant_gives_the_mx_plant_s_bits(model, monkeypatch):
    """team_plant_function of a small team is an SX Function; it evaluates to exactly
    what the MX graph it expands gives, on random states, inputs and parameters."""
    sc = dataclasses.replace(load_scenario("line-circle"), model=model)
    funcs = load_model_functions(model)
    plant = team_plant_function(sc, funcs)
    assert plant.is_a("SXFunction") and team_layout(sc).n_robots <= EXPAND_ROBOTS
    monkeypatch.setattr(step, "EXPAND_ROBOTS", 0)  # what a large team gets
    mx = team_plant_function(sc, funcs)
    assert mx.is_a("MXFunction")
    rng = np.random.default_rng(5)
    for _ in range(300):
        X = rng.normal(size=(6, 3))
        args = (rng.uniform(0, 20), X, rng.normal(size=3), 5 * rng.normal(size=(2, 2)),
                robot_parameters(sc, rng.uniform(-0.15, 0.15, size=(3, 2))), 0.05)  # fmt: skip
        for a, b in zip(plant(*args), mx(*args), strict=True):
            assert np.array_equal(np.array(a), np.array(b), equal_nan=True)


def test_the_plant_is_built_once_for_the_draws_of_a_team():
    sc = load_scenario("line-circle")
    funcs = load_model_functions(sc.model)
    first = sim.plant_of(sc, funcs)
    other_draw = dataclasses.replace(sc, duration=3.0, delta=dataclasses.replace(sc.delta, seed=9))
    assert sim.plant_of(other_draw, funcs) is first  # run-time values only
    moved = dataclasses.replace(
        sc,
        leader=dataclasses.replace(
            sc.leader, reference=dataclasses.replace(sc.leader.reference, pose0=(0.0, 0.0, 0.0))
        ),  # fmt: skip
    )
    assert sim.plant_of(moved, funcs) is not first  # the reference is compiled in

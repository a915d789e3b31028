"""The run plan and the backend seam: backends by name, a plant outside CasADi, the
combinations refused in one line."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from runtime.base.errors import FormationError
from runtime.scenario.spec import load_scenario
from runtime.sim import registry
from runtime.sim.backends import python as python_backend
from runtime.sim.plan import make_plan
from runtime.sim.plants import Plant
from runtime.sim.simulate import simulate, with_overrides
from runtime.team.plant import team_rk4_function


class _RK4Plant:
    """Eq. 3 by RK4 outside the team step: the plant protocol over CasADi's team RK4."""

    def __init__(self, scenario, funcs, P, stop_at: int | None = None) -> None:
        n = len(scenario.robot_ids)
        self.rk4 = team_rk4_function(
            funcs.robot_dynamics, n, scenario.dt, scenario.controller_every
        )
        self.T, self.P, self.stop_at = scenario.controller_period, P, stop_at
        self.X, self.n = None, 0

    def reset(self, X0):
        self.X, self.n = np.array(X0, dtype=float), 0

    def step(self, U):
        P = self.P
        self.X = np.array(self.rk4(self.n * self.T, self.X, U, P[0:2], P[2:5], P[5], P[6]))
        self.n += 1
        return self.X

    def stop_reason(self):
        return "the engine's robots collided" if self.n == self.stop_at else None


def _plan_parts():
    sc = with_overrides(load_scenario("line-circle-degraded"), duration=0.3)
    plan = make_plan(sc, "ra-smc")
    assert plan.paper is not None
    return sc, plan


def test_a_plant_outside_casadi_gives_the_python_backends_log():
    """The controllers' period step without the plant, and RK4 of eq. 3 as an external
    plant, under noise, a delayed lossy link and bounds: the log of the CasADi loop."""
    sc, plan = _plan_parts()
    plant = _RK4Plant(sc, plan.paper, plan.robot_parameters)
    assert isinstance(plant, Plant)
    outside = simulate(sc, "ra-smc", progress=False, plant=plant).log
    inside = simulate(sc, "ra-smc", progress=False).log
    assert outside.n_samples == inside.n_samples == 300
    for name in ("q", "dq", "l", "psi", "u", "d_hat", "theta_norm", "l_seen", "u_plant"):
        np.testing.assert_allclose(getattr(outside, name), getattr(inside, name), rtol=0,
                                   atol=1e-12, err_msg=name)  # fmt: skip
    assert float(np.max(np.abs(inside.l_seen - inside.l))) > 1e-4


def test_the_plants_stop_reason_ends_the_run_with_its_log():
    sc, plan = _plan_parts()
    run = simulate(sc, "smc", progress=False, plant=_RK4Plant(sc, plan.paper,
                   plan.robot_parameters, stop_at=120))  # fmt: skip
    assert run.stop is not None and run.stop.reason == "the engine's robots collided"
    assert run.stop.time == pytest.approx(0.12) and run.log.n_samples == 120


def test_backends_are_registered_by_name(monkeypatch):
    assert registry.names()[:3] == ("python", "c", "pil")
    calls = []

    @dataclasses.dataclass(frozen=True)
    class Counting:
        name: str = "counting"

        def run(self, plan, recording):
            calls.append(plan.n_periods)
            return python_backend.BACKEND.run(plan, recording)

    import types

    module = types.ModuleType("counting_backend")
    module.BACKEND = Counting()
    monkeypatch.setitem(__import__("sys").modules, "counting_backend", module)
    monkeypatch.setitem(registry._MODULES, "counting", "counting_backend")
    sc = with_overrides(load_scenario("line-circle"), duration=0.05)
    run = simulate(sc, "ra-smc", progress=False, backend="counting")
    assert calls == [50] and run.completed
    np.testing.assert_array_equal(run.log.l, simulate(sc, "ra-smc", progress=False).log.l)


@pytest.mark.parametrize(
    "kwargs, why",
    [
        ({"backend": "c", "plant": object()}, "a plant outside CasADi runs on --backend python"),
        ({"backend": "c", "target": "mps2-an386"}, "are for --backend pil only"),
        ({"backend": "gpu"}, "unknown backend 'gpu' (choose from python, c, pil)"),
        ({"log_every": 0}, "log_every must be a whole number >= 1"),
    ],
)
def test_a_meaningless_combination_is_refused_in_one_line(kwargs, why):
    sc = with_overrides(load_scenario("line-circle-degraded"), duration=0.05)
    with pytest.raises(FormationError) as err:
        make_plan(sc, "ra-smc", **kwargs)
    assert why in str(err.value) and "\n" not in str(err.value)


def test_the_plan_builds_its_step_once():
    _, plan = _plan_parts()
    assert plan.step() is plan.step() and plan.step(integrate=False) is not plan.step()
    assert plan.team_plant() is plan.team_plant()


class _EulerUnicycles:
    """A kinematic plant (eq. 1) outside CasADi: poses ``3 x N``, one Euler step of ``T``."""

    def __init__(self, T: float) -> None:
        self.T, self.q = T, None

    def reset(self, X0):
        assert X0.shape[0] == 3
        self.q = np.array(X0, dtype=float)

    def step(self, U):
        th = self.q[2]
        self.q = self.q + self.T * np.vstack([U[0] * np.cos(th), U[0] * np.sin(th), U[1]])
        return self.q.copy()

    def stop_reason(self):
        return None


def test_a_kinematic_plant_outside_casadi_closes_the_loop_of_a_first_order_team():
    sc = with_overrides(load_scenario("line-circle"), duration=0.1)
    sc = dataclasses.replace(sc, model="kinematic")
    run = simulate(sc, "ra-smc", progress=False, plant=_EulerUnicycles(sc.controller_period))
    log, T = run.log, sc.controller_period
    assert run.completed and log.n_samples == 100
    q, u = log.q, log.u_plant.reshape(100, -1, 2)  # (n, N, 3), (n, N, 2)
    th = q[:-1, :, 2]
    step = np.stack([u[:-1, :, 0] * np.cos(th), u[:-1, :, 0] * np.sin(th), u[:-1, :, 1]], -1)
    np.testing.assert_allclose(q[1:], q[:-1] + T * step, rtol=0, atol=1e-12)
    assert float(np.max(np.abs(log.u[:, :, 0]))) > 0.01  # the followers' controllers act


#: The most parameters a backend's entry point takes (issue: ``Backend.run(plan, recording)``
#: and, for the PIL backend's tests and cost runs, the link and a target hook).
MOST_PARAMETERS = 4


def test_no_backend_entry_point_takes_more_than_four_parameters():
    """Every registered backend's ``run`` and the modules behind them (the C loop, the
    PIL host loop): at most four parameters, the plan and the recording first."""
    import importlib
    import inspect

    entries = {name: registry.backend(name).run for name in registry.names()}
    for module in ("runtime.sim.csim", "runtime.pil.backend"):
        entries[module] = importlib.import_module(module).run
    assert {"python", "c", "pil"} <= set(entries)
    for name, run in entries.items():
        params = list(inspect.signature(run).parameters.values())
        assert len(params) <= MOST_PARAMETERS, (name, [p.name for p in params])
        assert [p.name for p in params[:2]] in (["plan", "recording"], ["plan", "rec"]), name
        assert not any(p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in params), name

"""The l-l scheme and the first-order models in the runtime: scenarios, the controllers
against the NumPy oracle (tests/oracles/schemes.py), the team's plant, the stop checks and
short closed loops."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from runtime.base.errors import FormationError, InputFileError
from runtime.control.fuzzy import FuzzyConfig
from runtime.control.law import follower_step_function
from runtime.control.ll_scheme import LL_CENTRES, SIN_GAMMA_MIN, ll_fuzzy_defaults
from runtime.control.sliding_mode import ControllerConfig
from runtime.model.functions import load_scheme_functions
from runtime.scenario.imperfections import SensingSpec
from runtime.scenario.spec import load_scenario, parse_scenario
from runtime.sim.simulate import simulate, with_overrides
from runtime.team.layout import robot_parameters
from runtime.team.step import load_team_models, team_plant_function
from tests.oracles import schemes as osc

BASE = """
name = "t"
[leader]
pose = [0.5, 0.0, 1.5707963267948966]
v = 0.5
w = 1.0
[[followers]]
id = 2
pose = [0.8, -0.4, 0.0]
desired = [0.3, 1.5707963267948966]
[[followers]]
id = 3
pose = [1.0, 0.5, 3.141592653589793]
desired = [0.4, 0.4]
leader = [1, 2]
"""


def _random_poses(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    return [np.array([*rng.uniform(-1, 1, 2), rng.uniform(-math.pi, math.pi)]) for _ in range(n)]


# ----------------------------------------------------------------- scenarios


def test_ll_triangle_mixes_the_schemes():
    sc = load_scenario("ll-triangle")
    assert [f.scheme for f in sc.followers] == ["l-psi", "l-l"]
    assert sc.followers[1].leader == 1 and sc.followers[1].leader_j == 2
    assert sc.model == "paper" and sc.model_ll == "l-l" and sc.has_ll
    assert sc.second_leader_indices().tolist() == [-1, 1]
    assert sc.fuzzy_ll == ll_fuzzy_defaults()
    models = load_team_models(sc)
    assert (models.lpsi.scheme, models.ll.scheme, models.order) == ("l-psi", "l-l", 2)


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        ("leader = [1, 2]", "leader = [2, 2]", "followers[1].leader", "must differ"),
        ("leader = [1, 2]", "leader = [1, 2, 3]", "followers[1].leader", "two, [i, j]"),
        ("leader = [1, 2]", "leader = [1, 9]", "followers[1].leader", "no robot number 9"),
        ("leader = [1, 2]", "leader = [1, 3]", "followers[1].leader", "itself"),
        ("desired = [0.4, 0.4]", "desired = [0.4, 0.04]", "followers[1].desired[1]", "radius"),
        ('name = "t"', 'name = "t"\nmodel_ll = "a\\nb"', "model_ll", "path to a model file"),
    ],
)
def test_ll_scenario_mistakes_name_the_key(old, new, key, words):
    with pytest.raises(InputFileError) as ei:
        parse_scenario(BASE.replace(old, new), "t.toml")
    assert ei.value.key == key and words in str(ei.value)


def test_model_ll_takes_a_path_relative_to_the_scenario_file(tmp_path):
    sc = parse_scenario(BASE.replace('name = "t"', 'name = "t"\nmodel_ll = "../m/x.toml"'),
                        str(tmp_path / "s" / "t.toml"))  # fmt: skip
    assert sc.model_ll == str(tmp_path / "m" / "x.toml")


def test_a_cycle_through_a_second_reference_is_refused():
    text = BASE + "[[followers]]\nid = 4\npose = [2.0, 0.0, 0.0]\ndesired = [0.4, 0.4]\n"
    text = text.replace("leader = [1, 2]", "leader = [1, 4]") + "leader = [1, 3]\n"
    with pytest.raises(InputFileError, match="cycle"):
        parse_scenario(text, "t.toml")


def test_fuzzy_ll_overrides_and_its_level_count():
    text = BASE + "[fuzzy.l-l]\ncentres = [0.0, 0.5, 1.0, 1.5, 2.0]\nwidths = 0.3\n"
    sc = parse_scenario(text, "t.toml")
    assert sc.fuzzy_ll.centres == ((0.0, 0.5, 1.0, 1.5, 2.0),) * 4
    assert sc.fuzzy_ll.widths == ((0.3,) * 5,) * 4
    assert sc.fuzzy == FuzzyConfig()
    bad = BASE + "[fuzzy.l-l]\ncentres = [0.0, 1.0, 2.0]\n"
    with pytest.raises(InputFileError) as ei:
        parse_scenario(bad, "t.toml")
    assert ei.value.key == "fuzzy.l-l.centres" and "5 levels" in str(ei.value)


def test_default_ll_memberships_suit_distances():
    cfg = ll_fuzzy_defaults()
    assert cfg.centres == LL_CENTRES and cfg.n_rules == 625
    assert cfg.centres[0][0] == 0.0 and cfg.centres[0][-1] == 1.5  # metres
    assert cfg.widths[2][0] == pytest.approx(0.5 / math.sqrt(2))  # m/s levels 0.5 apart


def test_a_model_of_the_wrong_scheme_is_refused():
    sc = dataclasses.replace(load_scenario("ll-triangle"), model_ll="paper")
    with pytest.raises(FormationError, match="need an l-l model"):
        load_team_models(sc)
    sc = dataclasses.replace(load_scenario("ll-triangle"), model_ll="l-l", model="l-l")
    with pytest.raises(FormationError, match="l-psi model"):
        load_team_models(sc)
    sc = dataclasses.replace(load_scenario("ll-triangle"), model="kinematic")
    with pytest.raises(FormationError, match="one order"):
        load_team_models(sc)


# ----------------------------------------------------------------- controllers


@pytest.mark.parametrize("variant", ["ra-smc", "smc", "ra-smc-sat"])
def test_ll_controller_matches_the_oracle(variant):
    funcs = load_scheme_functions("l-l")
    cfg = ControllerConfig(variant=variant)
    fcfg = ll_fuzzy_defaults()
    T, r = 1e-3, 0.05
    step = follower_step_function(funcs, T, cfg, fcfg)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q_i, q_j, q_k = _random_poses(rng, 3)
        dq_i, dq_j, dq_k = (rng.normal(size=3) for _ in range(3))
        x_d = rng.uniform(0.2, 1.0, 2)
        theta = rng.normal(size=(625, 2))
        out = step(np.c_[q_i, q_j], np.c_[dq_i, dq_j], q_k, dq_k, x_d, theta, r, np.zeros((2, 2)))
        x, dx, G = osc.ll_state(q_i, dq_i, q_j, dq_j, q_k, dq_k, r)
        u, s, dh, nxt = osc.ll_step(x, dx, x_d, G, theta, T, cfg, fcfg)
        assert np.array(out[4]).ravel() == pytest.approx(x, rel=1e-12)
        assert np.array(out[1]).ravel() == pytest.approx(s, rel=1e-10, abs=1e-12)
        assert np.array(out[2]).ravel() == pytest.approx(dh, rel=1e-10, abs=1e-12)
        assert np.array(out[0]).ravel() == pytest.approx(u, rel=1e-9)
        assert np.array(out[3]) == pytest.approx(nxt, rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("variant", ["ra-smc", "smc", "ra-smc-sat"])
def test_first_order_controller_matches_the_oracle(variant):
    funcs = load_scheme_functions("kinematic")
    assert (funcs.scheme, funcs.order) == ("l-psi", 1)
    cfg = ControllerConfig(variant=variant)
    fcfg = FuzzyConfig()
    T, r = 1e-3, 0.05
    step = follower_step_function(funcs, T, cfg, fcfg)
    rng = np.random.default_rng(4)
    for _ in range(5):
        q_i, q_k = _random_poses(rng, 2)
        x_d = np.array([rng.uniform(0.2, 1.0), rng.uniform(-3, 3)])
        theta = rng.normal(size=(625, 2))
        nan3 = np.full(3, np.nan)
        out = step(q_i, nan3, q_k, nan3, x_d, theta, r, np.zeros(2))
        x, G = osc.kinematic_state(q_i, q_k, r)
        u, s, dh, nxt = osc.first_order_step(x, x_d, G, theta, T, cfg, fcfg)
        assert math.isclose(float(out[4][0]), x[0], rel_tol=1e-12)
        assert float(out[1][1]) == pytest.approx(s[1], rel=1e-10, abs=1e-12)
        assert np.array(out[2]).ravel() == pytest.approx(dh, rel=1e-10, abs=1e-12)
        assert np.array(out[0]).ravel() == pytest.approx(u, rel=1e-9)
        assert np.array(out[3]) == pytest.approx(nxt, rel=1e-10, abs=1e-12)
        assert np.all(np.isfinite(np.array(out[0])))  # no rate reaches the law at order 1


def test_feedforward_adds_the_leaders_nominal_coupling():
    """ra-smc-ff: d_0 = sum_m L_m u_m (+ F, zero at rest), L by hand from eq. 1 and 3."""
    rng = np.random.default_rng(5)
    fcfg, T, r = FuzzyConfig(), 1e-3, 0.05
    theta = rng.normal(size=(625, 2))
    # l-l, order 2, every robot at rest (F = 0): row m of L_m is [e_m . (c_m, s_m) / l_m, 0]
    funcs = load_scheme_functions("l-l")
    q_i, q_j, q_k = _random_poses(rng, 3)
    U = rng.normal(size=(2, 2))
    z = np.zeros(3)
    x_d = np.array([0.5, 0.6])
    outs = {
        v: follower_step_function(funcs, T, ControllerConfig(variant=v), ll_fuzzy_defaults())(
            np.c_[q_i, q_j], np.c_[z, z], q_k, z, x_d, theta, r, U
        )
        for v in ("ra-smc", "ra-smc-ff")
    }
    d0 = []
    for m, q_m in enumerate((q_i, q_j)):
        e = osc.separation(q_m, q_k, r)
        d0.append(U[0, m] * (e[0] * math.cos(q_m[2]) + e[1] * math.sin(q_m[2])) / np.hypot(*e))
    dh_ff, dh = np.array(outs["ra-smc-ff"][2]).ravel(), np.array(outs["ra-smc"][2]).ravel()
    assert dh_ff - dh == pytest.approx(d0, rel=1e-9, abs=1e-12)
    _, _, G = osc.ll_state(q_i, z, q_j, z, q_k, z, r)
    du = np.array(outs["ra-smc-ff"][0]).ravel() - np.array(outs["ra-smc"][0]).ravel()
    assert du == pytest.approx(-np.linalg.solve(G, d0), rel=1e-7, abs=1e-9)
    # l-psi, order 1: dl = v_i e . (c_i, s_i) / l, dpsi = v_i (e_x s_i - e_y c_i) / l^2 - w_i
    funcs = load_scheme_functions("kinematic")
    q_i, q_k = _random_poses(rng, 2)
    u_i = rng.normal(size=2)
    x_d = np.array([0.5, 1.0])
    outs = {
        v: follower_step_function(funcs, T, ControllerConfig(variant=v), fcfg)(
            q_i, z, q_k, z, x_d, theta, r, u_i
        )
        for v in ("ra-smc", "ra-smc-ff")
    }
    e = osc.separation(q_i, q_k, r)
    ci, si, ll = math.cos(q_i[2]), math.sin(q_i[2]), float(np.hypot(*e))
    d0 = [u_i[0] * (e[0] * ci + e[1] * si) / ll, u_i[0] * (e[0] * si - e[1] * ci) / ll**2 - u_i[1]]
    dh_ff, dh = np.array(outs["ra-smc-ff"][2]).ravel(), np.array(outs["ra-smc"][2]).ravel()
    assert dh_ff - dh == pytest.approx(d0, rel=1e-9, abs=1e-12)


def test_a_variant_the_laws_do_not_have_is_refused(monkeypatch):
    import runtime.control.law as law

    monkeypatch.setattr(law, "LAW_VARIANTS", ("ra-smc",))  # a variant only the paper's law has
    with pytest.raises(ValueError, match="not available for the l-l scheme"):
        follower_step_function(
            load_scheme_functions("l-l"), 1e-3, ControllerConfig(variant="smc"), FuzzyConfig()
        )


# ----------------------------------------------------------------- plant and loops


def test_first_order_plant_integrates_eq_1_and_logs_the_end_rates():
    sc = with_overrides(load_scenario("line-circle"), duration=0.01)
    sc = dataclasses.replace(sc, model="kinematic")
    models = load_team_models(sc)
    delta = sc.draw_delta()
    plant = team_plant_function(sc, models)
    X = np.vstack([sc.initial_poses().T, np.zeros((3, 3))])
    u_f = np.array([[0.3, -0.2], [0.5, 0.1]])
    P = robot_parameters(sc, delta)
    x_next, _, u_lead, _, _, _ = plant(0.0, X, sc.leader.pose, u_f, P, sc.radius)
    x_next = np.array(x_next)
    # follower 2 by hand: eq. 1 with (I + Delta) and the follower's pi, RK4 of dt, held u
    d2 = delta[1]
    v, w = 0.3 * (1 + d2[0]), 0.5 * (1 + d2[1])
    amp, om = 0.2, math.pi
    q = X[0:3, 1].copy()

    def f(qq, t):
        p = amp * math.sin(om * t)
        return np.array([v * math.cos(qq[2]) + p, v * math.sin(qq[2]) + p, w + p])

    h = 1e-3
    k1 = f(q, 0)
    k2 = f(q + h / 2 * k1, h / 2)
    k3 = f(q + h / 2 * k2, h / 2)
    k4 = f(q + h * k3, h)
    q1 = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert x_next[0:3, 1] == pytest.approx(q1, rel=1e-12)
    assert x_next[3:6, 1] == pytest.approx(f(q1, h), rel=1e-12)
    assert np.array(u_lead).ravel()[0] == pytest.approx(0.5, abs=0.05)  # a velocity, v_r


def test_ll_triangle_closed_loop_logs_the_distances():
    sc = with_overrides(load_scenario("ll-triangle"), duration=2.0)
    run = simulate(sc, "ra-smc", progress=False)
    assert run.completed
    log = run.log
    r = sc.radius
    for n in (0, len(log.t) - 1):
        q = log.q[n]
        e1 = osc.separation(q[0], q[2], r)
        e2 = osc.separation(q[1], q[2], r)
        assert log.l[n, 1] == pytest.approx(np.hypot(*e1), rel=1e-12)
        assert log.psi[n, 1] == pytest.approx(np.hypot(*e2), rel=1e-12)
    err = np.abs(log.l[-1, 1] - 0.4) + np.abs(log.psi[-1, 1] - 0.4)
    assert err < 0.05 < np.abs(log.l[0, 1] - 0.4) + np.abs(log.psi[0, 1] - 0.4)


def test_a_castor_collinear_with_its_references_stops_the_run():
    # robot 3's castor (0.5, 0.45 + 0.05) on the line x = 0.5 through robots 1 and 2
    on_line = "pose = [0.5, 0.45, 1.5707963267948966]"
    text = BASE.replace("pose = [0.8, -0.4, 0.0]", "pose = [0.5, -0.4, 0.0]")
    text = text.replace("pose = [1.0, 0.5, 3.141592653589793]", on_line)
    sc = with_overrides(parse_scenario(text, "t.toml"), duration=0.2)
    run = simulate(sc, "ra-smc", progress=False)
    assert run.stop is not None and run.stop.follower == 3 and run.stop.time == 0.0
    assert "sin(gamma)" in run.stop.reason and "singular" in run.stop.reason
    # just off the line the run goes on
    text2 = text.replace(on_line, on_line.replace("0.5,", "0.56,"))
    sc2 = with_overrides(parse_scenario(text2, "t.toml"), duration=0.01)
    from runtime.team.step import ll_sin_gamma

    run2 = simulate(sc2, "ra-smc", progress=False)
    X0 = np.vstack([sc2.initial_poses().T, np.zeros((3, 3))]).T.reshape(-1, 1)
    assert abs(ll_sin_gamma(X0, sc2)[1, 0]) > SIN_GAMMA_MIN
    assert run2.completed


def test_line_circle_runs_on_the_kinematic_model():
    sc = with_overrides(load_scenario("line-circle"), duration=2.0)
    runs = {v: simulate(sc, v, progress=False, model="kinematic") for v in ("ra-smc", "smc")}
    for run in runs.values():
        assert run.completed
    log = runs["ra-smc"].log
    for n in (0, len(log.t) - 1):
        x, _ = osc.kinematic_state(log.q[n][0], log.q[n][1], sc.radius)
        assert log.l[n, 0] == pytest.approx(x[0], rel=1e-12)
    assert np.all(runs["smc"].log.d_hat == 0)
    assert np.any(log.d_hat != 0)


@pytest.mark.parametrize("variant", ["ra-smc", "smc", "ra-smc-ff"])
def test_the_c_backend_runs_the_kinematic_model_bit_for_bit(variant):
    sc = with_overrides(load_scenario("line-circle"), duration=1.0)
    py = simulate(sc, variant, progress=False, model="kinematic")
    c = simulate(sc, variant, progress=False, model="kinematic", backend="c")
    assert py.completed and c.completed and py.log.n_samples == c.log.n_samples == 1000
    for name in ("t", "q", "dq", "l", "psi", "s", "u", "d", "d_hat", "theta_norm", "u_leader"):
        np.testing.assert_array_equal(getattr(py.log, name), getattr(c.log, name), err_msg=name)


def test_an_ll_followers_own_noise_reaches_its_controller_on_both_backends():
    """Robot 3 (l-l) measures itself with noise, the others do not: its controller sees
    ``l_seen != l``, robot 2's sees the truth; the C backend's logs are the Python one's."""
    sc = with_overrides(load_scenario("ll-triangle"), duration=0.1)
    followers = list(sc.followers)
    followers[1] = dataclasses.replace(followers[1], sensing=SensingSpec(position=0.01))
    noisy = dataclasses.replace(sc, followers=tuple(followers))
    py = simulate(noisy, "ra-smc", progress=False).log
    c = simulate(noisy, "ra-smc", progress=False, backend="c").log
    assert np.array_equal(py.l_seen[:, 0], py.l[:, 0])
    assert 1e-4 < float(np.max(np.abs(py.l_seen[:, 1] - py.l[:, 1]))) < 0.1
    for name in ("l", "psi", "l_seen", "psi_seen", "x_seen", "u", "d_hat", "q", "dq"):
        np.testing.assert_array_equal(getattr(py, name), getattr(c, name), err_msg=name)


def test_the_ll_memberships_follow_the_level_count_of_fuzzy():
    text = BASE + "[fuzzy]\ncentres = [-1.0, 0.0, 1.0]\nwidths = 0.5\n"
    sc = parse_scenario(text, "t.toml")
    assert sc.fuzzy_ll.centres == ((0.0, 0.75, 1.5),) * 2 + ((-1.0, 0.0, 1.0),) * 2
    assert sc.fuzzy_ll.widths[0] == pytest.approx((0.75 / math.sqrt(2),) * 3)
    assert sc.fuzzy_ll.n_rules == sc.fuzzy.n_rules == 81

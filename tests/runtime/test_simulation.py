"""The closed loop of runtime.sim.simulate: an independent NumPy oracle, eq. (16)-(21) with the
plant's true accelerations, sliding-mode invariance (eq. 18), the discretised adaptive law,
the paper's four scenarios, clean stops, and ``formation simulate`` on the command line.
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from runtime.base.paths import GENERATED_DIR
from runtime.cli import main
from runtime.control import fuzzy
from runtime.control import sliding_mode as sm
from runtime.control.sliding_mode import VARIANTS, ControllerConfig
from runtime.results.metrics import follower_metrics, formation_error
from runtime.scenario.spec import load_scenario, scenario_names
from runtime.sim.simulate import initial_state, simulate, with_overrides
from runtime.team.layout import (
    CONSTANTS,
    STATE,
    chunk_function,
    initial_step_state,
    pack,
    quiet_period,
    run_constants,
    split_logs,
    team_layout,
    unpack,
)
from runtime.team.log import SimulationLog
from runtime.team.step import team_step_function
from tests.oracles import controller as oc
from tests.oracles import fuzzy as ofz
from tests.oracles import loop as nl

R = 0.05  # the paper's robot radius


@pytest.fixture(scope="module")
def funcs(paper_functions):
    return paper_functions


@pytest.fixture(scope="module")
def formation_accel():
    return ca.Function.load(str(GENERATED_DIR / "paper" / "casadi" / "formation_accel.casadi"))


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(textwrap.dedent(text))
    return path


def pose_at(l: float, psi: float, theta_k: float, leader=(0.0, 0.0, 0.0)) -> list[float]:
    """Follower pose whose castor is at ``[l, psi]`` (eq. 4-6) from ``leader``."""
    zeta = psi - math.pi + leader[2]
    cx, cy = leader[0] - l * math.cos(zeta), leader[1] - l * math.sin(zeta)
    return [cx - R * math.cos(theta_k), cy - R * math.sin(theta_k), theta_k]


# ----------------------------------------------------------------- runtime == NumPy oracle

#: Agreement of runtime.sim.simulate with tests/oracles/loop.py, per log key
#: ``max |a - b| / (1 + max |b|)``. Both evaluate the same expressions, in a different
#: order (CasADi's virtual machine vs NumPy), so they differ by rounding: ~1e-16 per
#: operation, grown by the loop (gains up to 15 1/s, adaptation 2e4) to a measured
#: <= 4e-15 over 0.5 s (and 3 s). A modelling difference (one period of delay, another
#: robot's Delta, pi at the wrong time) is >= 1e-6 (see the seed test below), so 1e-9
#: separates the two by three orders of magnitude on either side.
#: Why a short horizon: the ra-smc loop (sign law + adaptation gain 2e4) amplifies rounding
#: after t ~ 5 s (measured: a 1e-13 m shift of one start pose grows to 2.6e-6 m in l by
#: 15 s, runtime against itself), so over the full 20 s the two implementations agree to
#: ~1e-14 for smc and ra-smc-sat but only ~1e-2 (in u) for ra-smc; metrics are unaffected.
EQUIV_TOL = 1e-9
ARRAY_KEYS = ("q", "dq", "l", "psi", "s", "u", "d", "d_hat", "u_leader")


@pytest.mark.parametrize(
    ("name", "variant"),
    [
        ("line-circle", "ra-smc"),  # the other variants and scenario in make bench
        *(
            pytest.param(*c, marks=pytest.mark.slow)
            for c in [
                *(("line-circle", v) for v in VARIANTS if v != "ra-smc"),
                ("pentagon-line", "ra-smc"),
            ]
        ),
    ],
)
def test_runtime_equals_numpy_loop(funcs, paper_run, name, variant):
    sc = with_overrides(load_scenario(name), duration=0.5)
    run = paper_run(name, variant, 0.5)
    ref = nl.simulate_numpy(sc, variant, funcs, calls="buffer")
    assert run.stop is None and ref.stop is None
    np.testing.assert_array_equal(run.delta, ref.delta)
    for key in ("robot_ids", "follower_ids", "leader_index", "desired"):
        np.testing.assert_array_equal(getattr(run.log, key), getattr(ref.log, key))
    for key in ("controller", "scenario", "radius"):
        assert getattr(run.log, key) == getattr(ref.log, key)
    np.testing.assert_allclose(run.log.t, ref.log.t, rtol=0, atol=1e-12)
    assert run.log.t.size == 500
    diff = nl.max_difference(run.log, ref.log, ARRAY_KEYS)
    assert max(diff.values()) < EQUIV_TOL, diff
    # the horizon is not trivial: the followers moved and the leader is tracking
    assert np.ptp(run.log.l, axis=0).min() > 1e-3
    assert np.abs(run.log.u_leader).max() > 0.1


def test_oracle_detects_a_modelling_difference(funcs, paper_run):
    """Another Delta draw (eq. 30) moves the logs far beyond EQUIV_TOL."""
    sc = with_overrides(load_scenario("line-circle"), duration=0.5)
    run = paper_run("line-circle", "ra-smc", 0.5)
    other = nl.simulate_numpy(with_overrides(sc, seed=2), "ra-smc", funcs, calls="buffer")
    assert max(nl.max_difference(run.log, other.log, ARRAY_KEYS).values()) > 1e-6


def test_oracle_call_modes_agree(funcs):
    sc = with_overrides(load_scenario("line-circle"), duration=0.05)
    a = nl.simulate_numpy(sc, "ra-smc", funcs, calls="plain")
    b = nl.simulate_numpy(sc, "ra-smc", funcs, calls="buffer")
    for key in ARRAY_KEYS:
        np.testing.assert_array_equal(getattr(a.log, key), getattr(b.log, key))


# ----------------------------------------------------------------- (a) eq. 20 with the plant


@pytest.mark.parametrize("variant", VARIANTS)
def test_surface_dynamics_with_the_plants_true_acceleration(funcs, formation_accel, variant):
    """u_k of eq. (20) in the true eq. (7): ds/dt = d - d_hat - kappa s - eta sw(s).

    ``ds/dt = ddx - ddelta`` with ``ddelta = -lambda dx_e`` (constant x_d); ``ddx`` is the
    generated full output acceleration (true Delta_i, Delta_k, pi_i, pi_k, u_i), ``d`` the
    generated eq. (8) uncertainty: this ties relative_state, G_inv, uncertainty_d,
    formation_accel and the product's controller step (its d_hat against the NumPy
    oracle's basis) together. Velocities are generic (slipping):
    eq. (7) is exact for them too (generated/paper/REPORT.md).
    """
    cfg = ControllerConfig(variant=variant)
    fz = fuzzy.FuzzyConfig()
    lam, kappa, eta = (np.array(v) for v in (cfg.lam, cfg.kappa, cfg.eta))
    step = sm.controller_step_function(
        funcs.relative_state,
        funcs.G_inv,
        1e-3,
        cfg,
        fz,
        nominal_d=sm.nominal_d_function(funcs.uncertainty_d),
    )
    terms = ca.Function.load(str(GENERATED_DIR / "paper" / "casadi" / "formation_terms.casadi"))
    rng = np.random.default_rng(20)
    worst = 0.0
    for _ in range(40):
        q_i = rng.uniform([-1, -1, -math.pi], [1, 1, math.pi])
        dist, ang = rng.uniform(2.2 * R, 1.5), rng.uniform(-math.pi, math.pi)
        th_k = rng.uniform(-math.pi, math.pi)
        castor = q_i[:2] - dist * np.array([math.cos(ang), math.sin(ang)])
        q_k = np.array([*(castor - R * np.array([math.cos(th_k), math.sin(th_k)])), th_k])
        dq_i, dq_k = rng.normal(size=3), rng.normal(size=3)
        args = (q_i, dq_i, q_k, dq_k, R)
        l, psi, dl, dpsi, _ = (float(v) for v in funcs.relative_state(*args))
        assert l == pytest.approx(dist, abs=1e-12) and l > 2 * R
        x_d = np.array([rng.uniform(2 * R, 1.0), rng.uniform(-math.pi, math.pi)])
        Theta = rng.normal(scale=0.5, size=(fz.n_rules, 2))
        u_i, D_i, D_k = rng.normal(size=2), rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.15, 0.15, 2)
        u, s, dh, _, _ = (o.full().ravel() for o in step(*args[:4], x_d, Theta, R, u_i))
        pi_i, pi_k = rng.normal(scale=0.5, size=3), rng.normal(scale=0.2, size=3)
        full = (*args[:4], u_i, u, D_i, D_k, pi_i, pi_k, R)
        ddx = np.array(formation_accel(*full)).ravel()
        d = np.array(funcs.uncertainty_d(*full)).ravel()
        ds = ddx - (-lam * np.array([dl, dpsi]))
        sw = np.clip(s / cfg.boundary, -1, 1) if cfg.saturated else np.sign(s)
        d_hat = Theta.T @ ofz.basis(oc.fis_input([l, psi], [dl, dpsi], x_d, fz), fz)
        if cfg.feedforward:  # + L u_i + F of eq. (7), from the generated formation_terms
            _G, L, F, _P = terms(*args[:4], np.zeros(3), np.zeros(3), R)
            d_hat = d_hat + np.asarray(L) @ u_i + np.asarray(F).ravel()
        if cfg.compensated:
            np.testing.assert_allclose(dh, d_hat, rtol=1e-12, atol=1e-12)
        else:
            assert np.all(dh == 0)
        expected = d - dh - kappa * s - eta * sw
        scale = 1.0 + np.abs(ddx).max() + np.abs(d).max()
        worst = max(worst, float(np.abs(ds - expected).max() / scale))
        assert np.abs(ds - expected).max() <= 1e-9 * scale
        assert np.abs(u).max() > 0.0
    assert worst < 1e-12  # measured 5e-16 (rounding only)


# ----------------------------------------------------------------- (b) invariance, eq. 18

INVARIANCE = """
name = "invariance"
duration = 2.5
[leader]
pose = [0.0, 0.0, 0.0]
v = {v}
w = 0.0
delta = {delta_leader}
[[followers]]
id = 2
pose = {pose}
desired = [0.5, {{pi = 0.5}}]
delta = {delta_follower}
[disturbance.leader]
amplitude = 0.0
[disturbance.follower]
amplitude = 0.0
"""

#: "s is ~0": |s| below this from t1 on (T eta = 5e-4 is the chattering step of the
#: discrete sign law; s then wanders within ~0.01 while lambda |x_e| is ~0.3).
S_ZERO = 0.01


def _surface_window(log: dict) -> tuple[np.ndarray, np.ndarray, float]:
    """Times and x_e over the first second after s stays within S_ZERO, and t1."""
    t = log.t
    e = formation_error(log.l, log.psi, log.desired)[:, 0]
    off = np.nonzero(np.abs(log.s[:, 0]).max(axis=1) > S_ZERO)[0]
    start = int(off[-1]) + 1 if off.size else 0
    assert start < t.size - 1000, "s never settled"
    w = slice(start, start + 1000)
    return t[w], e[w], float(t[start])


@pytest.mark.parametrize("v", [0.0, 0.5], ids=["leader-fixed", "leader-straight"])
def test_sliding_mode_invariance_to_matched_uncertainty(funcs, tmp_path, v):
    """Delta only (pi = 0): on s = 0 the error obeys dx_e = -lambda x_e (eq. 17-18).

    The sole SMC (no d_hat) at the paper's gains: the decay rate of each component of x_e
    over one second after reaching matches lambda = (2.3, 2.0) to 1 % (measured: 0.25 %)
    and is the same for two opposite Delta draws (to 0.5 %), although the reaching phases
    differ. (R-A SMC, not asserted here: its d_hat keeps s off zero on average, measured
    rates 3-7 % above lambda in the same runs.)
    """
    lam = np.array(ControllerConfig().lam)
    pose = pose_at(0.8, math.pi / 2 + 0.4, 0.3)
    runs = []
    for dl, df in (([0.1, 0.1], [0.15, -0.15]), ([-0.1, 0.05], [-0.15, 0.15])):
        text = INVARIANCE.format(v=v, pose=pose, delta_leader=dl, delta_follower=df)
        run = simulate(load_scenario(write(tmp_path, "inv", text)), "smc", funcs, progress=False)
        assert run.stop is None
        runs.append(run)
    rates = []
    for run in runs:
        t, e, t1 = _surface_window(run.log)
        assert np.all(np.abs(e) > 0.005) and np.all(np.sign(e) == np.sign(e[0]))
        rate = np.array([-np.polyfit(t, np.log(np.abs(e[:, c])), 1)[0] for c in (0, 1)])
        np.testing.assert_allclose(rate, lam, rtol=0.01)
        # and pointwise: x_e(t) = x_e(t1) exp(-lambda (t - t1)) within 1 % of x_e(t1)
        model = e[0] * np.exp(-lam * (t - t1)[:, None])
        assert np.all(np.abs(e - model).max(axis=0) < 0.01 * np.abs(e[0]))
        rates.append(rate)
    np.testing.assert_allclose(rates[0], rates[1], rtol=0.005)
    # Delta did change the motion (the reaching phase), so the agreement is invariance
    assert np.abs(runs[0].log.l - runs[1].log.l).max() > 1e-3


# ----------------------------------------------------------------- (c) adaptive law (eq. 21)


@pytest.mark.parametrize("variant", VARIANTS)
def test_discretised_adaptive_law_in_the_step_function(funcs, variant):
    """Theta_{n+1} = Theta_n + T xi_n s_n^T diag(1/Gamma) from the logged s and own xi.

    One period of runtime.team.step.team_step_function and three of chunk_function, from a
    moving team (random velocities) and a random Theta_0; xi from tests.oracles.fuzzy.basis of
    the FIS input [l, psi_a, dl, dpsi] (tests.oracles.controller.fis_input) with
    dx = s - lambda x_e recovered from the log.
    """
    sc = load_scenario("line-circle")
    cfg = sc.controller.with_variant(variant)
    lay = team_layout(sc)
    M, F, T = lay.n_rules, lay.n_followers, sc.controller_period
    step = team_step_function(sc, cfg, funcs)
    rng = np.random.default_rng(5)
    X0 = initial_state(sc)
    X0[3:, :] = rng.normal(scale=0.3, size=(3, X0.shape[1]))
    Theta0 = rng.normal(scale=0.1, size=(M, 2 * F))
    state = initial_step_state(sc, X0) | {"Theta": Theta0}
    consts = run_constants(sc, sc.draw_delta())
    lam, gamma = np.array(cfg.lam), np.array(cfg.gamma)
    x_d = sc.desired()

    def by_hand(theta, l, psi, s):
        theta = theta.copy()
        for f in range(F):
            x_e = oc.formation_error(np.array([l[f], psi[f]]), np.zeros(2), x_d[f])[0]
            dx = s[f] - lam * x_e
            xi = ofz.basis(oc.fis_input([l[f], psi[f]], dx, x_d[f], sc.fuzzy), sc.fuzzy)
            if cfg.compensated:
                theta[:, 2 * f : 2 * f + 2] += T * np.outer(xi, s[f] / gamma)
        return theta

    out = step.call({"t": 0.0} | state | consts | quiet_period(sc))
    l, psi = np.array(out["l"]).ravel(), np.array(out["psi"]).ravel()
    s = np.array(out["s"]).reshape(F, 2)
    assert np.abs(s).min() > 1e-3  # a real update
    Theta1 = np.array(out["Theta_next"])
    expected = by_hand(Theta0, l, psi, s)
    np.testing.assert_allclose(Theta1, expected, rtol=1e-12, atol=1e-12)
    if cfg.compensated:
        assert np.abs(Theta1 - Theta0).max() > 1e-3  # T / Gamma = 20: a visible step
    else:
        assert np.array_equal(Theta1, Theta0)

    K = 3
    quiet = quiet_period(sc)
    W = np.tile(np.concatenate([quiet["e"].ravel(order="F"), quiet["arrive"]])[:, None], K)
    S_K, L = chunk_function(step, K, T)(0.0, pack(state, STATE), pack(consts, CONSTANTS), W)
    rows = split_logs(np.array(L), sc)
    theta = Theta0
    for k in range(K):
        lk, psik = rows["l"][:, k], rows["psi"][:, k]
        theta = by_hand(theta, lk, psik, rows["s"][:, k].reshape(F, 2))
    got = unpack(np.array(S_K).ravel(), step, STATE)["Theta"]
    np.testing.assert_allclose(got, theta, rtol=1e-11, atol=1e-11)


# ----------------------------------------------------------------- (d) the paper's scenarios

#: Formation reached: over the last second of 6 s, |l - l^d| < 2 mm and |psi - psi^d| <
#: 0.02 rad (1.1 deg). Measured (seed 1): at most 0.61 mm and 3.9e-3 rad over t in [5, 6]
#: for every follower of the four scenarios, so the bounds have a 3-5x margin over the
#: switching ripple, yet are 1.5 % of the smallest desired distance (0.13 m) and ~100x below
#: the initial errors (>= 0.1 m or >= 0.5 rad).
E_L_MAX, E_PSI_MAX = 2e-3, 0.02


@pytest.mark.parametrize(
    "name",
    [
        "line-circle",  # the other three scenarios (20 s in both controllers) in make bench
        *(
            pytest.param(n, marks=pytest.mark.slow)
            for n in ("triangle-circle", "line-sine", "pentagon-line")
        ),
    ],
)
def test_paper_scenarios_reach_their_formation(paper_run, name):
    """The first 6 s of the 20 s run (the same periods a 6 s run computes)."""
    assert name in scenario_names()
    run = paper_run(name, "ra-smc")
    assert run.completed and run.log.t.size == 20000
    n = 6000
    t = run.log.t[:n]
    assert t[-1] == pytest.approx(6.0 - 1e-3)
    e = formation_error(run.log.l[:n], run.log.psi[:n], run.log.desired)
    assert np.all((np.abs(e[0, :, 0]) > 0.1) | (np.abs(e[0, :, 1]) > 0.5))
    last = t >= 5.0
    assert np.abs(e[last, :, 0]).max() < E_L_MAX
    assert np.abs(e[last, :, 1]).max() < E_PSI_MAX


# ----------------------------------------------------------------- (e) stops

SINGLE = """
name = "{name}"
duration = {duration}
[leader]
pose = [0.0, 0.0, 0.0]
v = 0.0
w = 0.0
[[followers]]
id = 7
pose = {pose}
desired = [{l_d}, 0.5]
{extra}
"""


def _single(tmp_path, name, pose, l_d=0.3, extra="", duration=3.0) -> Path:
    text = SINGLE.format(name=name, pose=pose, l_d=l_d, extra=extra, duration=duration)
    return write(tmp_path, name, text)


#: overshoot: l^d = 0.052 m just above r; the sole SMC, approaching from 0.35 m, undershoots
#: through l = r at t = 1.677 s. inside: the follower's castor starts 0.03 m from the leader.
SINGULAR = {
    "overshoot": dict(pose=[0.3, 0.0, 3.14159], l_d=0.052, variant="smc"),
    "inside": dict(pose=[0.08, 0.0, math.pi], l_d=0.3, variant="ra-smc"),
}


@pytest.mark.parametrize(
    "case", [c if c == "overshoot" else pytest.param(c, marks=pytest.mark.slow) for c in SINGULAR]
)
def test_singular_state_stops_cleanly(funcs, tmp_path, case):
    c = SINGULAR[case]
    sc = load_scenario(_single(tmp_path, f"singular-{case}", c["pose"], c["l_d"]))
    run = simulate(sc, c["variant"], funcs, progress=False)
    assert run.stop is not None and not run.completed
    assert run.stop.follower == 7
    assert "follower 7" in run.stop.reason and "singular" in run.stop.reason
    log = run.log
    n = log.t.size
    # the rows before the period where l <= r, kept; the stop names that period and its l
    assert n * sc.controller_period == pytest.approx(run.stop.time)
    assert np.all(log.l[:, 0] > R)
    l_stop = float(run.stop.reason.split("l = ")[1].split(" m")[0])
    assert l_stop <= R
    for key in ARRAY_KEYS:
        assert getattr(log, key).shape[0] == n and np.all(np.isfinite(getattr(log, key)))
    if case == "overshoot":
        assert run.stop.time > 1.0 and n > 1000
    else:
        assert run.stop.time == 0.0 and n == 0
    # the oracle stops at the same period for the same follower
    ref = nl.simulate_numpy(sc, c["variant"], funcs, calls="buffer")
    assert ref.stop == ("close", pytest.approx(run.stop.time), 7)
    assert max(nl.max_difference(log, ref.log, ARRAY_KEYS).values()) < EQUIV_TOL


def test_singular_stop_through_the_cli(tmp_path, capsys):
    c = SINGULAR["overshoot"]
    path = _single(tmp_path, "singular-cli", c["pose"], c["l_d"])
    out = tmp_path / "out"
    rc = main(["simulate", str(path), "--controller", "smc", "--out", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "smc stopped at t = " in err and "singular" in err and "follower 7" in err
    assert (out / "log-smc.npz").is_file() and (out / "metrics.json").is_file()
    metrics = json.loads((out / "metrics.json").read_text())
    run = metrics["runs"]["smc"]
    assert run["completed"] is False and run["stop"]["follower"] == 7
    assert f"t = {run['stop']['time']:.3f} s" in err and run["stop"]["time"] > 1.0
    assert metrics["metrics"] and metrics["metrics"][0]["follower"] == 7
    with np.load(out / "log-smc.npz") as z:
        # the log ends one period before the stop, where l <= r
        assert z["t"][-1] + 1e-3 == pytest.approx(run["stop"]["time"]) and z["l"][-1, 0] > R
        assert np.all(np.isfinite(z["q"]))


@pytest.mark.parametrize("gains", ["kappa = [1e300, 1e300]", "eta = 1e300"])
def test_non_finite_state_stops_cleanly(funcs, tmp_path, gains):
    path = _single(tmp_path, "absurd", [0.6, 0.0, 0.0], extra=f"[controller]\n{gains}\n")
    sc = load_scenario(path)
    run = simulate(sc, "ra-smc", funcs, progress=False)
    assert run.stop is not None and "non-finite" in run.stop.reason
    assert run.stop.follower == 7  # the only follower's values are the non-finite ones
    log = run.log
    for key in ARRAY_KEYS:
        assert np.all(np.isfinite(getattr(log, key)))
    assert log.t.size >= 1 and run.stop.time == pytest.approx(log.t.size * 1e-3)
    with np.errstate(all="ignore"):
        ref = nl.simulate_numpy(sc, "ra-smc", funcs, calls="buffer")
    assert ref.stop == ("nonfinite", pytest.approx(run.stop.time), None)


# ----------------------------------------------------------------- (f) the command line


@pytest.mark.parametrize(
    ("edit", "key"),
    [('radius = "big"', "radius"), ("speed = 3", "speed"), ("dt = 0", "dt")],
)
def test_bad_scenario_through_the_cli(tmp_path, capsys, edit, key):
    path = _single(tmp_path, "bad", [0.6, 0.0, 0.0])
    path.write_text(edit + "\n" + path.read_text())
    rc = main(["simulate", str(path), "--out", str(tmp_path / "o"), "--no-figures"])
    captured = capsys.readouterr()
    assert rc == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err
    assert str(path) in lines[0] and f"'{key}'" in lines[0]
    assert not (tmp_path / "o").exists()


def test_bad_name_and_bad_override(tmp_path, capsys):
    assert main(["simulate", "no-such-scenario", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "line-circle" in err and len(err.strip().splitlines()) == 1
    assert main(["simulate", "line-circle", "--duration", "-1", "--out", str(tmp_path)]) == 2
    assert "--duration" in capsys.readouterr().err


def test_simulate_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for option in ("--controller", "--duration", "--dt", "--seed", "--out", "--no-figures"):
        assert option in out
    assert "--json" in out


def test_json_metrics(tmp_path, capsys):
    args = ["simulate", "line-circle", "--controller", "smc", "--duration", "0.05", "--json"]
    rc = main([*args, "--no-figures", "--out", str(tmp_path)])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    m = follower_metrics(SimulationLog.from_npz(tmp_path / "log-smc.npz"))
    rows = data["metrics"]
    assert [row["follower"] for row in rows] == [2, 3]
    for f, row in enumerate(rows):
        assert set(m) <= set(row) and row["controller"] == "smc"
        assert all(isinstance(row[k], float) for k in m)
        # the metrics of the log read back from its file are the printed ones
        assert all(row[k] == float(m[k][f]) or math.isnan(row[k]) for k in m)
    assert data["runs"]["smc"]["completed"] is True
    assert data["scenario"] == "line-circle"


# ----------------------------------------------------------------- (g) R-A SMC vs SMC, §4.1


def test_ra_smc_beats_smc_on_line_circle(paper_run):
    """Second-half RMS of l and psi errors, 20 s at 1 kHz (§4.1, Fig. 6).

    Measured (seed 1), R-A SMC vs SMC, followers 2 and 3: RMS e_l 4.1e-5 / 1.5e-4 m vs
    1.2e-4 / 4.8e-3 m; RMS e_psi 1.8e-3 / 1.1e-3 rad vs 1.7e-2 / 9.7e-3 rad.
    """
    sc = load_scenario("line-circle")
    assert sc.duration == 20.0 and sc.controller_period == 1e-3
    m = {}
    for v in ("ra-smc", "smc"):
        run = paper_run("line-circle", v)
        assert run.completed
        m[v] = follower_metrics(run.log)
    for key in ("rms_l", "rms_psi"):
        assert np.all(m["ra-smc"][key] < m["smc"][key]), (key, m["ra-smc"][key], m["smc"][key])
    assert np.all(m["ra-smc"]["rms_psi"] < 0.2 * m["smc"]["rms_psi"])

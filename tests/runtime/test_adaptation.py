"""The adaptive laws of ``[controller.adaptation]`` (docs/adaptation.md): eq. (21) as
printed (the default, unchanged), its sigma-modification and its projection, in the
CasADi step (Python backend), the exported C (C backend, export replay) and against the
NumPy oracle (tests/oracles/controller.py ``adapt``)."""

from __future__ import annotations

import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest

from runtime import cli
from runtime import export as ex
from runtime.base.errors import FormationError
from runtime.control.sliding_mode import ControllerConfig, controller_step_function
from runtime.scenario.spec import SCENARIO_DIR, load_scenario, parse_scenario
from runtime.sim.simulate import simulate, with_overrides
from tests.oracles import controller as oc
from tests.oracles import fuzzy as of

HAVE_CC = shutil.which("gcc") is not None and shutil.which("make") is not None
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="gcc and make are needed")

BASE = (SCENARIO_DIR / "line-circle.toml").read_text()
#: The laws as a scenario writes them; the bound binds within the first second.
LAWS = {
    "paper": "",
    "sigma": '[controller.adaptation]\nlaw = "sigma"\nsigma = 0.5\n',
    "projection": '[controller.adaptation]\nlaw = "projection"\nbound = 50.0\n',
}


def scenario_text(law: str) -> str:
    return BASE.replace('name = "line-circle"', f'name = "lc-{law}"') + "\n" + LAWS[law]


def scenario(law: str):
    return parse_scenario(scenario_text(law), f"lc-{law}.toml")


@pytest.fixture(scope="module")
def fns() -> ex.ControllerModel:
    return ex.load_controller_model("paper")


# --------------------------------------------------------------------------- config


def test_config_defaults_and_parsing():
    cfg = load_scenario("line-circle").controller
    assert (cfg.adaptation, cfg.sigma, cfg.bound) == ("paper", 0.0, 0.0)
    sig = scenario("sigma").controller
    assert (sig.adaptation, sig.sigma, sig.bound) == ("sigma", 0.5, 0.0)
    proj = scenario("projection").controller
    assert (proj.adaptation, proj.bound) == ("projection", 50.0)
    # with_variant keeps the law (the paper's comparisons change the variant only)
    assert proj.with_variant("ra-smc-sat").bound == 50.0
    assert sig.with_variant("smc").adaptation == "sigma"
    with pytest.raises(ValueError, match="needs sigma > 0"):
        ControllerConfig(adaptation="sigma")
    with pytest.raises(ValueError, match="needs bound > 0"):
        ControllerConfig(adaptation="projection")
    with pytest.raises(ValueError, match="bound must be"):
        ControllerConfig(bound=float("nan"))


BAD = [
    ('law = "leaky"', "controller.adaptation.law", "expected one of"),
    ("sigma = -0.1", "controller.adaptation.sigma", ">= 0"),
    ("sigma = nan", "controller.adaptation.sigma", "finite"),
    ("sigma = inf", "controller.adaptation.sigma", "finite"),
    ("sigma = 1000.0", "controller.adaptation.sigma", "sigma * controller_period must be < 1"),
    ('law = "sigma"', "controller.adaptation.sigma", "law 'sigma' needs sigma > 0"),
    ('law = "sigma"\nsigma = 0.0', "controller.adaptation.sigma", "needs sigma > 0"),
    ('law = "projection"', "controller.adaptation.bound", "law 'projection' needs bound > 0"),
    ("bound = inf", "controller.adaptation.bound", "finite"),
    ("bound = -1.0", "controller.adaptation.bound", ">= 0"),
    ('bound = "big"', "controller.adaptation.bound", "expected"),
    ("gain = 1.0", "controller.adaptation.gain", "unknown key"),
]


@pytest.mark.parametrize(("body", "key", "problem"), BAD)
def test_every_config_error_is_one_line_naming_the_key(body, key, problem):
    text = BASE + f"\n[controller.adaptation]\n{body}\n"
    with pytest.raises(FormationError) as err:
        parse_scenario(text, "bad.toml")
    msg = str(err.value)
    assert "\n" not in msg and "bad.toml" in msg and key in msg and problem in msg, msg


def test_sigma_times_period_is_checked_against_the_scenarios_period():
    text = BASE.replace("controller_period = 1e-3", "controller_period = 2e-3")
    ok = text + '\n[controller.adaptation]\nlaw = "sigma"\nsigma = 499.0\n'
    assert parse_scenario(ok, "ok.toml").controller.sigma == 499.0
    with pytest.raises(FormationError, match=r"controller\.adaptation\.sigma"):
        parse_scenario(ok.replace("499.0", "500.0"), "bad.toml")


def test_cli_reports_a_config_error_on_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(BASE + '\n[controller.adaptation]\nlaw = "projection"\n')
    assert cli.main(["simulate", str(path), "--no-figures", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "controller.adaptation.bound" in err


# --------------------------------------------------------------------------- the step


def _step(fns, law_cfg: ControllerConfig, T: float = 1e-3) -> ca.Function:
    return controller_step_function(fns.relative_state, fns.G_inv, T, law_cfg)


def test_sigma_with_s_zero_decays_as_a_power(fns):
    """Robots at rest with x^d their own relative state: s = 0 exactly (eq. 16), so the
    sigma law leaves Theta_{n+1} = Theta_n (1 - T sigma) and Theta_n = Theta_0 (1 - T sigma)^n."""
    T, sigma = 1e-3, 0.5
    cfg = ControllerConfig(adaptation="sigma", sigma=sigma)
    fn = _step(fns, cfg, T)
    q_i, q_k, zero = np.array([0.0, 0.0, 0.3]), np.array([-0.1, -0.12, 0.2]), np.zeros(3)
    r = 0.05
    rel = fns.relative_state(q_i, zero, q_k, zero, r)
    x_d = np.array([float(rel[0]), float(rel[1])])
    theta0 = np.random.default_rng(1).normal(size=(625, 2))
    theta = theta0.copy()
    leak = 1.0 - T * sigma
    expected = theta0.copy()
    for _ in range(200):
        out = fn(q_i, zero, q_k, zero, x_d, theta, r, np.zeros(2))
        assert np.all(np.asarray(out[1]) == 0.0)  # s held zero
        theta = np.asarray(out[3])
        expected = expected * leak
        np.testing.assert_array_equal(theta, expected)  # one multiplication per step
    np.testing.assert_allclose(theta, theta0 * leak**200, rtol=1e-13, atol=0)
    # the paper's law keeps Theta where s = 0
    same = _step(fns, ControllerConfig(), T)(q_i, zero, q_k, zero, x_d, theta0, r, np.zeros(2))[3]
    np.testing.assert_array_equal(np.asarray(same), theta0)


@pytest.mark.parametrize("law", list(LAWS))
def test_step_matches_the_oracle_and_projection_keeps_the_ball(fns, law):
    """Over a closed-loop line-circle input sequence, every Theta_{n+1} of the CasADi step
    equals the oracle's adapt to 1e-12; under projection every |Theta_q| <= bound and the
    bound is reached (the projection acted)."""
    sc = scenario(law)
    cfg, T, r = sc.controller, sc.controller_period, sc.radius
    fn = _step(fns, cfg, T)
    inp = ex.closed_loop_inputs(load_scenario("line-circle"), 1000, 0)
    theta = np.zeros((625, 2))
    norms = []
    for n in range(inp.n_steps):
        ld, fl = inp.leader[n], inp.follower[n]
        args = (ld[:3], ld[3:], fl[:3], fl[3:], r)
        out = fn(*args[:4], inp.desired[n], theta, r, np.zeros(2))
        s, nxt = np.asarray(out[1]).ravel(), np.asarray(out[3])
        a = np.array([float(v) for v in fns.relative_state(*args)[:4]])
        xi = of.basis(oc.fis_input(a[:2], a[2:], inp.desired[n], sc.fuzzy), sc.fuzzy)
        want = oc.adapt(theta, xi, s, T, cfg)
        assert np.max(np.abs(nxt - want)) <= 1e-12 * (1.0 + np.max(np.abs(want)))
        norms.append(np.linalg.norm(nxt, axis=0))
        theta = nxt
    norms = np.array(norms)
    if law == "projection":
        assert np.all(norms <= cfg.bound * (1 + 1e-14))
        assert abs(norms.max() - cfg.bound) <= 1e-12 * cfg.bound
        assert (np.abs(norms - cfg.bound) < 1e-9).sum() > 100  # acting for many steps
    else:
        assert norms.max() > 50.0  # the other laws go beyond the projection's ball


# --------------------------------------------------------------------------- backends


def test_default_law_gives_the_numbers_of_eq_21():
    """The default (law "paper") is eq. (21) as before the robust laws existed: the final
    u, d_hat and l of a 2 s line-circle run (Python backend, the wrapped psi input of the
    FIS, ``[fuzzy] psi_input = "wrapped"``) as computed then, and an explicit
    ``law = "paper"`` with sigma and bound set (both ignored) gives the same log."""
    wrapped = BASE + '\n[fuzzy]\npsi_input = "wrapped"\n'
    run = simulate(
        with_overrides(parse_scenario(wrapped, "lc.toml"), duration=2.0), "ra-smc", progress=False
    )
    np.testing.assert_allclose(
        run.log.u[-1],
        [[-0.433181217398809, 5.9129810050915], [0.0543337897205803, 0.5115362738975253]],
        rtol=1e-9,
        atol=1e-12,
    )
    np.testing.assert_allclose(
        run.log.d_hat[-1],
        [[0.11047612513787144, -1.7500519740641083], [-0.4577129870855894, -0.4769985730499609]],
        rtol=1e-9,
        atol=1e-12,
    )
    np.testing.assert_allclose(run.log.l[-1], [0.13416518883552864, 0.2640717430805457], rtol=1e-12)
    text = wrapped + '\n[controller.adaptation]\nlaw = "paper"\nsigma = 0.3\nbound = 7.0\n'
    explicit = simulate(
        with_overrides(parse_scenario(text, "lc.toml"), duration=2.0), "ra-smc", progress=False
    )
    for name in ("u", "s", "d_hat", "l", "psi", "q", "dq"):
        np.testing.assert_array_equal(getattr(explicit.log, name), getattr(run.log, name))


@needs_cc
@pytest.mark.parametrize("law", list(LAWS))
def test_python_and_c_backends_agree_bit_for_bit(law, tmp_path, monkeypatch):
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    sc = with_overrides(scenario(law), duration=2.0)
    py = simulate(sc, "ra-smc", progress=False)
    c = simulate(sc, "ra-smc", progress=False, backend="c")
    assert py.completed and c.completed
    for name in ("t", "q", "dq", "l", "psi", "s", "u", "d", "d_hat", "u_leader"):
        assert np.array_equal(getattr(py.log, name), getattr(c.log, name)), name
    if law != "paper":  # the law changes the run
        base = simulate(
            with_overrides(load_scenario("line-circle"), duration=2.0), "ra-smc", progress=False
        )
        assert np.max(np.abs(base.log.d_hat - py.log.d_hat)) > 1e-3


@needs_cc
@pytest.mark.parametrize("law", list(LAWS))
def test_export_replays_its_closed_loop_with_each_law(law, fns, tmp_path, capsys):
    """``formation export-c --scenario PATH`` with the law set: the export's self-test passes
    (its golden vectors come from the law), and fsmc_replay on the closed-loop states of
    the scenario gives the reference's u to 1e-9 and its final Theta."""
    path = tmp_path / f"lc-{law}.toml"
    path.write_text(scenario_text(law))
    out = tmp_path / "lib"
    assert cli.main(["export-c", "--scenario", str(path), "--out", str(out)]) == 0
    capsys.readouterr()
    header = (out / "fsmc_controller.h").read_text()
    assert "#define FSMC_ADAPT_SIGMA 1" in header and "int adaptation;" in header
    source = (out / "fsmc_controller.c").read_text()
    macro = {
        "paper": "FSMC_ADAPT_PAPER",
        "sigma": "FSMC_ADAPT_SIGMA",
        "projection": "FSMC_ADAPT_PROJECTION",
    }[law]
    assert f"cfg->adaptation = {macro};" in source
    readme = (out / "README.md").read_text()
    assert "| `sigma` |" in readme and "| `bound` |" in readme and "| `adaptation` |" in readme
    ex.make(out, "replay")
    defaults = ex.controller_defaults(load_scenario(path))
    n = 1000
    inputs = ex.closed_loop_inputs(defaults.scenario, n, 0)
    g = ex.golden_vectors(defaults, fns, n, source=lambda sc, k: inputs)
    text = ex.replay_text(inputs.leader, inputs.follower, inputs.desired)
    proc = subprocess.run(
        [str(out / "build" / "fsmc_replay")], input=text, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    got = ex.parse_replay(proc.stdout, 625)
    assert np.all(got.codes == 0)
    assert np.max(np.abs(got.u - g.u) / (1.0 + np.abs(g.u))) <= 1e-9
    scale = 1.0 + np.max(np.abs(g.theta))
    assert np.max(np.abs(got.theta - g.theta)) / scale < 1e-13
    if law == "projection":  # inside the ball (reached during the run: the step test)
        assert np.linalg.norm(got.theta, axis=0).max() <= 50.0 * (1 + 1e-14)

"""The exported controller's C for the l-l scheme and for first-order models.

``fsmc_controller.{h,c}`` rendered for ``generated/l-l`` and ``generated/kinematic``
compiles with the strict flags in double and float, and ``fsmc_step`` replayed (through
the export's ``fsmc_replay``) over a Python-backend closed loop gives that run's ``u``,
``s`` and ``d_hat`` bit for bit in double (the golden replay of these models); the
l-l singular set and the distance checks are refused with their codes. (The templates
branch on the model's scheme only: the paper's controller is what it was.)
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from runtime.base.banner import banner, template_label
from runtime.base.templating import render
from runtime.ccode.reals import strict_flags
from runtime.control.fuzzy import initial_theta
from runtime.export.reference import fsmc_reference_step
from runtime.export.replay import parse_replay, replay_text
from runtime.fsmc.codes import CODE
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import load_controller_model, scheme_of
from runtime.fsmc.render import FILES_TEMPLATES, controller_context, controller_files
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate, with_overrides

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

CASES = {  # model -> (scenario, model key, follower index, uses the l-l FIS)
    "l-l": ("ll-triangle", None, 1, True),
    "kinematic": ("line-circle", "kinematic", 0, False),
}


def _defaults(model: str) -> ControllerDefaults:
    scen, _, _, ll = CASES[model]
    sc = load_scenario(scen)
    fz = sc.fuzzy_ll if ll else sc.fuzzy
    return ControllerDefaults(sc.controller, fz, sc.controller_period, sc.radius, sc)


def _build(model: str, real: str, folder: Path) -> Path:
    fns = load_controller_model(model, any_scheme=True)
    defaults = _defaults(model)
    files = controller_files(fns, defaults, real, command="test")
    context = controller_context(fns, defaults, real, "test")
    template, style = FILES_TEMPLATES["fsmc_replay.c"]
    files["fsmc_replay.c"] = render(
        template, banner=banner(style, "test", template_label(template)), **context
    )
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    sources = [name for name in files if name.endswith(".c")]
    exe = folder / "fsmc_replay"
    flags = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off"]
    subprocess.run(
        ["gcc", *flags, *strict_flags(real), "-O2", "-o", str(exe), *sources, "-lm"],
        cwd=folder,
        check=True,
        capture_output=True,
        text=True,
    )
    return exe


@pytest.fixture(scope="module")
def tools(tmp_path_factory) -> dict[tuple[str, str], Path]:
    root = tmp_path_factory.mktemp("scheme-c")
    return {(m, r): _build(m, r, root / f"{m}-{r}") for m in CASES for r in ("double", "float")}


def test_the_schemes_are_told_by_the_functions():
    ll = scheme_of(load_controller_model("l-l", any_scheme=True).relative_state)
    kin = scheme_of(load_controller_model("kinematic", any_scheme=True).relative_state)
    paper = scheme_of(load_controller_model("paper", any_scheme=True).relative_state)
    assert (ll.ll, ll.order, ll.n_refs, ll.state_size) == (True, 2, 2, 6)
    assert (kin.ll, kin.order, kin.n_refs, kin.state_size) == (False, 1, 1, 3)
    assert not paper.extended


def test_the_header_documents_what_each_model_takes(tools):
    ll = (tools[("l-l", "double")].parent / "fsmc_controller.h").read_text()
    assert "#define FSMC_N_REFS 2" in ll and "#define FSMC_STATE_SIZE 6" in ll
    assert "leader[FSMC_N_REFS * FSMC_STATE_SIZE]" in ll and "robots i then j" in ll
    kin = (tools[("kinematic", "double")].parent / "fsmc_controller.h").read_text()
    assert "#define FSMC_STATE_SIZE 3" in kin and "[x, y, theta], a pose" in kin
    assert "[v, w] (m/s, rad/s)" in kin


def _closed_loop(model: str):
    scen, model_key, f, _ = CASES[model]
    sc = with_overrides(load_scenario(scen), duration=0.5)
    run = simulate(sc, "ra-smc", progress=False, model=model_key)
    assert run.completed
    log = run.log
    order = 1 if model == "kinematic" else 2
    states = log.states if order == 2 else log.q
    refs = [int(sc.leader_indices()[f])]
    if sc.followers[f].leader_j is not None:
        refs.append(int(sc.second_leader_indices()[f]))
    leader = np.hstack([states[:, r].reshape(log.n_samples, -1) for r in refs])
    follower = states[:, f + 1].reshape(log.n_samples, -1)
    desired = np.tile(log.desired[f], (log.n_samples, 1))
    inputs = np.zeros((log.n_samples, 2 * len(refs)))
    return log, f, replay_text(leader, follower, desired, inputs), (leader, follower, desired)


def _reference(model: str, leader, follower, desired):
    """Codes and u of the Python ``fsmc_step`` over the rows, from Theta = 0."""
    fns = load_controller_model(model, any_scheme=True)
    defaults = _defaults(model)
    theta = initial_theta(defaults.fuzzy)
    codes, us = [], []
    for k in range(len(desired)):
        res = fsmc_reference_step(leader[k], follower[k], desired[k], theta, defaults, fns)
        codes.append(res.code)
        us.append(res.u if res.u is not None else [np.nan, np.nan])
        theta = res.theta
    return np.array(codes), np.array(us), theta


@pytest.mark.parametrize("model", list(CASES))
def test_fsmc_step_replays_the_python_closed_loop_bit_for_bit(tools, model):
    log, f, text, _ = _closed_loop(model)
    out = subprocess.run(
        [str(tools[(model, "double")])], input=text, capture_output=True, text=True, check=True
    )
    rep = parse_replay(out.stdout, 625)
    assert np.all(rep.codes == 0) and rep.codes.size == log.n_samples
    np.testing.assert_array_equal(rep.u, log.u[:, f])
    np.testing.assert_array_equal(rep.s, log.s[:, f])
    np.testing.assert_array_equal(rep.d_hat, log.d_hat[:, f])
    out32 = subprocess.run(
        [str(tools[(model, "float")])], input=text, capture_output=True, text=True, check=True
    )
    rep32 = parse_replay(out32.stdout, 625)
    assert np.all(rep32.codes == 0)
    # float: the same law to its precision over the first steps (before the errors compound)
    rel = np.abs(rep32.u[:20] - log.u[:20, f]) / (1.0 + np.abs(log.u[:20, f]))
    assert float(np.max(rel)) < 1e-3


@pytest.mark.parametrize("model", list(CASES))
def test_the_golden_replay_of_the_python_fsmc_step(tools, model):
    """The Python fsmc_step (the golden vectors' reference) against the C, 1e-9 in double."""
    _, _, text, (leader, follower, desired) = _closed_loop(model)
    n = 60
    codes, u, theta = _reference(model, leader[:n], follower[:n], desired[:n])
    lines = "".join(text.splitlines(keepends=True)[:n])
    out = subprocess.run(
        [str(tools[(model, "double")])], input=lines, capture_output=True, text=True, check=True
    )
    rep = parse_replay(out.stdout, 625)
    np.testing.assert_array_equal(rep.codes, codes)
    assert float(np.max(np.abs(rep.u - u) / (1.0 + np.abs(u)))) <= 1e-9
    assert float(np.max(np.abs(rep.theta - theta))) <= 1e-9


def test_the_ll_controller_refuses_its_singular_set_and_close_robots(tools):
    exe = tools[("l-l", "double")]
    z = [0.0, 0.0, 0.0]
    r = 0.05
    # castor (0.5, 0.5) on the line x = 0.5 through robots at (0.5, 0) and (0.5, -0.4)
    i, j = [0.5, 0.0, 0.0, *z], [0.5, -0.4, 0.0, *z]
    on_line = [0.5, 0.5 - r, np.pi / 2, *z]
    off_line = [0.7, 0.5 - r, np.pi / 2, *z]
    close = [0.5, 0.02 - r, np.pi / 2, *z]  # castor 0.02 m from robot i
    rows = [
        [*i, *j, *on_line, 0.4, 0.6, 0, 0, 0, 0],
        [*i, *j, *off_line, 0.4, 0.6, 0, 0, 0, 0],
        [*i, *j, *close, 0.4, 0.6, 0, 0, 0, 0],
        [*i, *j, *off_line, 0.4, 0.04, 0, 0, 0, 0],  # l_jk^d <= r
    ]
    text = "".join(" ".join(repr(float(v)) for v in row) + "\n" for row in rows)
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    codes = parse_replay(out.stdout, 625).codes.tolist()
    fns, defaults = load_controller_model("l-l", any_scheme=True), _defaults("l-l")
    theta = initial_theta(defaults.fuzzy)
    ref = [
        fsmc_reference_step(row[:12], row[12:18], row[18:20], theta, defaults, fns).code
        for row in np.array(rows, dtype=float)
    ]
    assert ref == codes
    assert codes == [
        CODE["FSMC_ERR_SINGULAR"].value,
        0,
        CODE["FSMC_ERR_TOO_CLOSE"].value,
        CODE["FSMC_ERR_BAD_DESIRED"].value,
    ]


@pytest.mark.parametrize(
    ("team", "model", "followers"), [("mixed", "l-l", (1, 2)), ("kinematic", "kinematic", (0,))]
)
def test_the_closed_loop_replay_holds_under_every_imperfection(
    tools, tmp_path, team, model, followers
):
    """The export's closed-loop golden inputs (runtime.export.golden.closed_loop_inputs:
    what each follower saw under sensing noise, a delayed lossy link and input bounds,
    tests/sim/teams.py) through the exported fsmc_step in double give the logged u, s,
    d_hat bit for bit, and the Python reference (the golden vectors') gives the same u."""
    from runtime.export.golden import closed_loop_inputs
    from tests.sim.teams import KINEMATIC, MIXED, write

    n = 150
    text = {"mixed": MIXED, "kinematic": KINEMATIC}[team]
    sc = with_overrides(load_scenario(write(tmp_path, text, team)), duration=n * 1e-3)
    log = simulate(sc, "ra-smc", progress=False).log
    fns, defaults = load_controller_model(model, any_scheme=True), _defaults(model)
    for f in followers:
        inp = closed_loop_inputs(sc, n, f)
        assert float(np.max(np.abs(inp.follower[:, :2] - log.q[:n, f + 1, :2]))) > 1e-4
        rows = replay_text(inp.leader, inp.follower, inp.desired, inp.leader_inputs)
        out = subprocess.run(
            [str(tools[(model, "double")])], input=rows, capture_output=True, text=True, check=True
        )
        rep = parse_replay(out.stdout, 625)
        assert np.all(rep.codes == 0) and rep.codes.size == n
        np.testing.assert_array_equal(rep.u, log.u[:n, f])
        np.testing.assert_array_equal(rep.s, log.s[:n, f])
        np.testing.assert_array_equal(rep.d_hat, log.d_hat[:n, f])
        theta = initial_theta(defaults.fuzzy)
        for k in (0, 1, 2):
            res = fsmc_reference_step(
                inp.leader[k], inp.follower[k], inp.desired[k], theta, defaults, fns,
                inp.leader_inputs[k],
            )  # fmt: skip
            np.testing.assert_array_equal(res.u, log.u[k, f])
            theta = res.theta

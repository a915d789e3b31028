"""The C error contract (runtime/fsmc/codes.py) is the one source of the codes and the
order of the checks: the rendered fsmc_controller.c, the export's README, the Python
reference of fsmc_step, the C backend's loop and the Python backend's stop rule follow it.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from runtime.base.templating import render
from runtime.export import reference
from runtime.fsmc import codes
from runtime.fsmc.defaults import controller_defaults
from runtime.fsmc.model import load_controller_model
from runtime.fsmc.render import controller_context, controller_files
from runtime.scenario.spec import load_scenario
from runtime.team import stops
from runtime.team.layout import NORM_LANES


@pytest.fixture(scope="module")
def fns():
    return load_controller_model("paper")


@pytest.fixture(scope="module")
def defaults():
    return controller_defaults(load_scenario("line-circle"))


def _collapse(seq: list[str]) -> list[str]:
    """``seq`` with runs of equal neighbours reduced to one."""
    return [x for i, x in enumerate(seq) if i == 0 or seq[i - 1] != x]


def _body(c_text: str, signature: str) -> str:
    start = c_text.index(signature)
    return c_text[start : c_text.index("\n}\n", start)]


def _returns(body: str, prefix: str) -> list[str]:
    return re.findall(rf"return ({prefix}\w+);", body)


def test_codes_and_checks_are_consistent():
    names = [c.name for c in codes.CODES]
    values = [c.value for c in codes.CODES]
    assert len(set(names)) == len(names) and values == list(range(len(values)))
    assert codes.CODE["FSMC_OK"].value == 0
    for checks in (codes.STEP_CHECKS, codes.INIT_CHECKS):
        assert len({c.name for c in checks}) == len(checks)
        assert all(c.code in codes.CODE and c.code != "FSMC_OK" for c in checks)
    # every error code is returned by some check of fsmc_init or fsmc_step
    used = {c.code for c in (*codes.STEP_CHECKS, *codes.INIT_CHECKS)}
    assert used == set(names) - {"FSMC_OK"}
    sim = [c.value for c in codes.SIM_CODES]
    assert sim == list(range(len(sim))) and codes.SIM_CODES[0].stop is None
    # the stops of stops.first_bad, and the l-l singular set of runtime/team/step.py
    assert {c.stop for c in codes.SIM_CODES if c.stop} == {*stops.STOP_KINDS, stops.SINGULAR}
    assert all((c.stop is None) or (c.error is None) for c in codes.SIM_CODES)


@pytest.mark.parametrize("real", ["double", "float"])
def test_rendered_c_returns_the_declared_codes_in_order(fns, defaults, real):
    files = controller_files(fns, defaults, real, command="test")
    c_text = files["fsmc_controller.c"]
    step = _returns(_body(c_text, "int fsmc_step("), "FSMC_")
    assert step[-1] == "FSMC_OK" and "FSMC_OK" not in step[:-1]
    assert _collapse(step[:-1]) == _collapse([c.code for c in codes.STEP_CHECKS])
    init = _returns(_body(c_text, "int fsmc_init("), "FSMC_")
    assert init[:-1] == [c.code for c in codes.INIT_CHECKS] and init[-1] == "FSMC_OK"
    header = files["fsmc_controller.h"]
    for c in codes.CODES:
        assert re.search(rf"^#define {c.name} {c.value} /\* ", header, re.M), c.name


def test_template_runs_every_declared_check_in_order(fns, defaults):
    """Each check's code is a marker of its own: the markers in fsmc_step's returns are
    exactly STEP_CHECKS, in order (a check with several returns appears once)."""
    context = controller_context(fns, defaults, "double", "test")
    context["fail"] = {
        kind: {c.name: f"CHECK_{c.name}" for c in checks}
        for kind, checks in (("step", codes.STEP_CHECKS), ("init", codes.INIT_CHECKS))
    }
    c_text = render("fsmc/controller.c.jinja", banner="", **context)
    step = _returns(_body(c_text, "int fsmc_step("), "CHECK_")
    assert _collapse(step) == [f"CHECK_{c.name}" for c in codes.STEP_CHECKS]
    assert len(step) > len(codes.STEP_CHECKS)  # several returns of one check collapsed
    init = _returns(_body(c_text, "int fsmc_init("), "CHECK_")
    assert init == [f"CHECK_{c.name}" for c in codes.INIT_CHECKS]


def test_readme_lists_the_checks_in_order(fns, defaults):
    from runtime.export.render import export_files

    text = export_files(fns, defaults, "double")["README.md"]
    lines = re.findall(r"^(\d+)\. (.*): `(FSMC_\w+)`$", text, re.M)
    assert [(int(n), code) for n, _, code in lines] == [
        (i + 1, c.code) for i, c in enumerate(codes.STEP_CHECKS)
    ]
    for (_, what, _), c in zip(lines, codes.STEP_CHECKS, strict=True):
        assert what.startswith(c.what) and ("(not for smc)" in what) == c.adaptive
    for c in codes.CODES:
        assert f"| `{c.name}` | {c.value} | {c.doc} |" in text


def test_reference_has_one_predicate_per_python_check():
    assert list(reference.FAILS) == [c.name for c in codes.STEP_CHECKS if not c.c_only]


@pytest.mark.parametrize("variant", ["ra-smc", "smc"])
def test_reference_runs_the_checks_in_the_declared_order(fns, defaults, monkeypatch, variant):
    """The reference evaluates the checks in STEP_CHECKS' order, whatever that order is."""
    from runtime.export.golden import open_loop_inputs

    d = type(defaults)(
        defaults.controller.with_variant(variant),
        defaults.fuzzy,
        defaults.period,
        defaults.radius,
        defaults.scenario,
    )
    inp = open_loop_inputs(d.scenario, 2)
    seen: list[str] = []

    def recorder(name, fail):
        def check(st):
            seen.append(name)
            return fail(st)

        return check

    monkeypatch.setattr(reference, "FAILS", {n: recorder(n, f) for n, f in reference.FAILS.items()})
    for order in (codes.STEP_CHECKS, tuple(reversed(codes.STEP_CHECKS))):
        seen.clear()
        monkeypatch.setattr(reference, "STEP_CHECKS", order)
        res = reference.fsmc_reference_step(
            inp.leader[1], inp.follower[1], inp.desired[1], np.zeros((625, 2)), d, fns
        )
        assert res.code == 0
        assert seen == [
            c.name for c in order if not c.c_only and (d.controller.compensated or not c.adaptive)
        ]


def test_reference_returns_the_first_failing_checks_code(fns, defaults, monkeypatch):
    """A NaN leader position fails the input check and makes l NaN too: the code is the
    one of whichever of the two checks comes first in STEP_CHECKS."""
    from runtime.export.golden import open_loop_inputs

    inp = open_loop_inputs(defaults.scenario, 2)
    leader = inp.leader[0].copy()
    leader[0] = np.nan
    args = (leader, inp.follower[0], inp.desired[0], np.zeros((625, 2)), defaults, fns)
    assert reference.fsmc_reference_step(*args).code == codes.CODE["FSMC_ERR_NONFINITE_INPUT"].value
    swapped = list(codes.STEP_CHECKS)
    i, j = (next(k for k, c in enumerate(swapped) if c.name == n) for n in ("inputs", "l"))
    swapped[i], swapped[j] = swapped[j], swapped[i]
    monkeypatch.setattr(reference, "STEP_CHECKS", tuple(swapped))
    assert reference.fsmc_reference_step(*args).code == codes.CODE["FSMC_ERR_OVERFLOW"].value


@pytest.mark.parametrize("ll", [False, True])
def test_sim_driver_prints_the_declared_codes_and_ranks_stops_as_outcome(ll):
    """The loop's stops in the order of stops.first_bad; with l-l followers the order of
    runtime/team/step.py chunk_problem (l <= r, then the l-l singular set, then the others)."""
    text = render(
        "csim/driver.c.jinja",
        banner="",
        plant_header="plant.h",
        sim_codes=codes.SIM_CODES,
        layout="{}",
        robot_rows=9,
        ll=ll,
        norm_lanes=NORM_LANES,
    )
    for c in codes.SIM_CODES:
        assert re.search(rf"^#define {c.name} {c.value} /\* ", text, re.M), c.name
    loop = text[text.index("for (n = start; n < start + count; ++n)") :]
    assigned = _collapse(re.findall(r"return (FSIM_\w+);", loop))
    by_name = {c.name: c for c in codes.SIM_CODES}
    kinds = [by_name[n].stop for n in assigned if by_name[n].stop]
    want = list(stops.STOP_KINDS)
    if ll:
        want.insert(want.index(stops.CLOSE) + 1, stops.SINGULAR)
    assert _collapse(kinds) == want


def test_first_bad_ranks_a_tie_by_stop_kinds(monkeypatch):
    """Period 1 has a follower at l <= r and a non-finite value: the first kind wins."""
    rows = {
        "l": np.array([[0.3, 0.02, 0.3], [0.3, 0.3, 0.3]]),
        "u": np.array([[0.0, np.nan, 0.0], [0.0, 0.0, 0.0]]),
    }
    assert stops.first_bad(rows, 0.05) == (1, stops.CLOSE, 0)
    monkeypatch.setattr(stops, "STOP_KINDS", (stops.NONFINITE, stops.CLOSE))
    # the non-finite value is follower 0's alone: the stop names it
    assert stops.first_bad(rows, 0.05) == (1, stops.NONFINITE, 0)
    rows["l"][0, 1] = 0.3
    rows["u"][0, 1] = 0.0
    assert stops.first_bad(rows, 0.05) is None


def test_singular_is_g_inv_alone_overflow_of_u_and_desired_before_the_state():
    by_code: dict[str, list[str]] = {}
    for c in codes.STEP_CHECKS:
        by_code.setdefault(c.code, []).append(c.name)
    assert by_code["FSMC_ERR_SINGULAR"] == ["g_inv"]
    assert by_code["FSMC_ERR_BAD_DESIRED"] == ["desired"]
    assert "u" in by_code["FSMC_ERR_OVERFLOW"]
    names = [c.name for c in codes.STEP_CHECKS]
    assert names.index("inputs") < names.index("desired") < names.index("l")
    assert [c.name for c in codes.INIT_CHECKS] == [
        "null",
        "config",
        "law",
        "sigma",
        "bound",
        "normal",
    ]


def test_reference_refuses_a_bad_desired_state(fns, defaults):
    """l^d <= r (Remark 4) or a non-finite desired entry: FSMC_ERR_BAD_DESIRED, whatever
    the state's l; a NaN state entry is reported first (FSMC_ERR_NONFINITE_INPUT)."""
    from runtime.export.golden import open_loop_inputs

    inp = open_loop_inputs(defaults.scenario, 2)
    theta = np.zeros((625, 2))
    r = defaults.radius
    bad = codes.CODE["FSMC_ERR_BAD_DESIRED"].value
    step = reference.fsmc_reference_step
    for l_d, psi_d in ((r, 0.5), (0.5 * r, 0.5), (-1.0, 0.5), (np.nan, 0.5), (0.3, np.inf)):
        res = step(inp.leader[0], inp.follower[0], [l_d, psi_d], theta, defaults, fns)
        assert res.code == bad and res.u is None and res.theta is theta
    assert (
        step(inp.leader[0], inp.follower[0], [r * (1 + 1e-9), 0.5], theta, defaults, fns).code == 0
    )
    on_leader = inp.leader[0].copy()  # the follower's centre on the leader's: l = r
    assert step(inp.leader[0], on_leader, [r, 0.5], theta, defaults, fns).code == bad
    nan_leader = inp.leader[0].copy()
    nan_leader[4] = np.nan
    assert step(nan_leader, inp.follower[0], [r, 0.5], theta, defaults, fns).code == (
        codes.CODE["FSMC_ERR_NONFINITE_INPUT"].value
    )


def test_reference_reports_overflow_of_u_as_overflow(fns, defaults):
    """kappa = the largest double: kappa s overflows, G^-1 is finite: FSMC_ERR_OVERFLOW."""
    from runtime.control.sliding_mode import ControllerConfig
    from runtime.export.golden import open_loop_inputs

    inp = open_loop_inputs(defaults.scenario, 2)
    for variant in ("ra-smc", "smc"):
        cc = ControllerConfig(variant, kappa=(1.7976931348623157e308, 15.0))
        d = type(defaults)(cc, defaults.fuzzy, defaults.period, defaults.radius, defaults.scenario)
        res = reference.fsmc_reference_step(
            inp.leader[0], inp.follower[0], inp.desired[0], np.zeros((625, 2)), d, fns
        )
        assert res.code == codes.CODE["FSMC_ERR_OVERFLOW"].value, variant
        assert np.all(np.isfinite(fns.g_inv(inp.leader[0], inp.follower[0], d.radius)))


def test_python_configs_refuse_subnormal_values(fns, defaults, tmp_path):
    """The rule of fsmc_init's isnormal check on the Python side: ControllerConfig,
    FuzzyConfig (o and 2 o^2), the scenario's radius and period (one-line errors), and the
    export of a float controller whose defaults are subnormal in float."""
    from runtime.base.errors import FormationError
    from runtime.control.fuzzy import FuzzyConfig
    from runtime.control.sliding_mode import ControllerConfig
    from runtime.export.render import export_files
    from runtime.scenario.spec import SCENARIO_DIR

    tiny = 2.2250738585072014e-308
    for kw in (
        {"lam": (tiny / 2, 2.0)},
        {"kappa": (5.0, 5e-324)},
        {"eta": (1e-310, 0.5)},
        {"gamma": (5e-5, tiny / 4)},
        {"boundary": 1e-320},
    ):
        with pytest.raises(ValueError, match="subnormal"):
            ControllerConfig(**kw)
    ControllerConfig(lam=(tiny, tiny), boundary=tiny)  # the smallest normal is fine
    for w in (1e-310, 1e-160, 1e160):  # o subnormal; 2 o^2 subnormal; 2 o^2 overflows
        with pytest.raises(ValueError, match="normal"):
            FuzzyConfig(widths=((w,) * 5,) * 4)
    FuzzyConfig(centres=((0.0,) * 5,) * 4, widths=((1e-150,) * 5,) * 4)
    text = (SCENARIO_DIR / "line-circle.toml").read_text()
    for old, new, key in (
        ("radius = 0.05", "radius = 1e-310", "radius"),
        ("controller_period = 1e-3", "controller_period = 1e-320", "controller_period"),
    ):
        assert old in text
        path = tmp_path / "s.toml"
        path.write_text(text.replace(old, new))
        with pytest.raises(FormationError, match=f"key '{key}': must be a normal number"):
            load_scenario(str(path))
    path.write_text(text + "\n[controller]\ngamma = [5e-320, 1.0]\n")
    with pytest.raises(FormationError, match="subnormal") as info:
        load_scenario(str(path))
    assert "\n" not in str(info.value)
    d = type(defaults)(
        ControllerConfig(gamma=(1e-40, 1e-40)),
        defaults.fuzzy,
        defaults.period,
        defaults.radius,
        defaults.scenario,
    )
    export_files(fns, d, "double")
    with pytest.raises(FormationError, match="gamma .* is not a normal float"):
        export_files(fns, d, "float")

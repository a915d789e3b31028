"""The C error contract (runtime/fsmc/codes.py) is the one source of the codes and the
order of the checks: the rendered fsmc_controller.c, the export's README, the Python
reference of fsmc_step, the C backend's loop and the Python backend's stop rule follow it.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from runtime import outcome
from runtime.base.templating import render
from runtime.export import reference
from runtime.fsmc import codes
from runtime.fsmc.defaults import controller_defaults
from runtime.fsmc.model import load_controller_model
from runtime.fsmc.render import controller_context, controller_files
from runtime.scenario import load_scenario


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
    assert {c.stop for c in codes.SIM_CODES if c.stop} == set(outcome.STOP_KINDS)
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
    c_text = render("fsmc_controller.c.jinja", banner="", **context)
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

    d = type(defaults)(defaults.controller.with_variant(variant), defaults.fuzzy,
                       defaults.period, defaults.radius, defaults.scenario)
    inp = open_loop_inputs(d.scenario, 2)
    seen: list[str] = []

    def recorder(name, fail):
        def check(st):
            seen.append(name)
            return fail(st)
        return check

    monkeypatch.setattr(reference, "FAILS",
                        {n: recorder(n, f) for n, f in reference.FAILS.items()})
    for order in (codes.STEP_CHECKS, tuple(reversed(codes.STEP_CHECKS))):
        seen.clear()
        monkeypatch.setattr(reference, "STEP_CHECKS", order)
        res = reference.fsmc_reference_step(inp.leader[1], inp.follower[1], inp.desired[1],
                                       np.zeros((625, 2)), d, fns)
        assert res.code == 0
        assert seen == [c.name for c in order
                        if not c.c_only and (d.controller.compensated or not c.adaptive)]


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


def test_sim_driver_prints_the_declared_codes_and_ranks_stops_as_outcome():
    text = render("csim_driver.c.jinja", banner="", plant_header="plant.h",
                  sim_codes=codes.SIM_CODES, layout="")
    for c in codes.SIM_CODES:
        assert re.search(rf"^#define {c.name} {c.value} /\* ", text, re.M), c.name
    loop = text[text.index("for (n = start; n < start + count; ++n)") :]
    assigned = _collapse(re.findall(r"return (FSIM_\w+);", loop))
    by_name = {c.name: c for c in codes.SIM_CODES}
    kinds = [by_name[n].stop for n in assigned if by_name[n].stop]
    assert _collapse(kinds) == list(outcome.STOP_KINDS)


def test_first_bad_ranks_a_tie_by_stop_kinds(monkeypatch):
    """Period 1 has a follower at l <= r and a non-finite value: the first kind wins."""
    rows = {"l": np.array([[0.3, 0.02, 0.3], [0.3, 0.3, 0.3]]),
            "u": np.array([[0.0, np.nan, 0.0], [0.0, 0.0, 0.0]])}
    assert outcome.first_bad(rows, 0.05) == (1, outcome.CLOSE, 0)
    monkeypatch.setattr(outcome, "STOP_KINDS", (outcome.NONFINITE, outcome.CLOSE))
    assert outcome.first_bad(rows, 0.05) == (1, outcome.NONFINITE, 0)  # follower 0's u alone
    rows["l"][0, 1] = 0.3
    rows["u"][0, 1] = 0.0
    assert outcome.first_bad(rows, 0.05) is None

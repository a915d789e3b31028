"""The export states the model it was generated from (runtime/export/model_text.py): a model
whose castor offset (0.07 m) is not the robot radius (0.05 m) gets 0.07 m stated as the
castor offset in the README and the header, and ``radius`` described as the radius alone;
the facts are read off the generated functions (runtime/model/facts.py) and agree with the
model files they came from."""

from __future__ import annotations

import re

import numpy as np
import pytest

from derive.model_file import load_model
from runtime.cli.models import resolve
from runtime.export.render import export_files
from runtime.fsmc.defaults import controller_defaults
from runtime.fsmc.model import load_controller_model
from runtime.model.facts import model_facts
from runtime.model.reference import shipped_models
from runtime.scenario.spec import load_scenario

CASTOR = """name = "castor7"
scheme = "l-psi"
order = 2
[robot]
castor_offset = 0.07
[uncertainty]
parameter_variation = false
disturbance = "none"
"""


@pytest.fixture(scope="module")
def castor(tmp_path_factory):
    """A model file with castor_offset = 0.07 m, generated into a private cache."""
    root = tmp_path_factory.mktemp("castor")
    path = root / "castor7.toml"
    path.write_text(CASTOR, encoding="utf-8")
    mp = pytest.MonkeyPatch()
    mp.setenv("FORMATION_CACHE", str(root / "cache"))
    try:
        yield resolve(path)
    finally:
        mp.undo()


@pytest.mark.timeout(300)
def test_the_export_states_the_models_castor_offset_and_radius_as_what_it_is(castor):
    defaults = controller_defaults(load_scenario("line-circle"))
    assert defaults.radius == 0.05
    files = export_files(
        load_controller_model(castor), defaults, "double", facts=model_facts(castor)
    )
    readme, header = files["README.md"], files["fsmc_controller.h"]
    model_row = re.search(r"^\| castor offset \| (.*) \|$", readme, re.M)
    assert model_row and model_row.group(1).startswith("0.07 m, baked into `fsmc_castor7_casadi.c`")
    radius_row = re.search(r"^\| `radius` \| 0.05 m \| (.*) \|$", readme, re.M)
    assert radius_row and "castor" not in radius_row.group(1)
    assert "| disturbance | `none`" in readme and "| parameter variation | not modelled |" in readme
    assert "castor offset 0.07 m, baked into fsmc_castor7_casadi.c" in header
    radius_line = next(line for line in header.splitlines() if "fsmc_real radius;" in line)
    assert "castor" not in radius_line and "robot radius r" in radius_line
    # and it is the offset the model computes with, whatever the radius: a leader 1 m
    # ahead of the follower's centre is 1 - 0.07 m from its measured point
    fns = load_controller_model(castor)
    leader = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for r in (0.05, 0.2):
        assert fns.relative(leader, np.zeros(6), r)[0] == pytest.approx(0.93, abs=1e-12)


def test_the_paper_export_says_radius_is_the_castor_offset():
    facts = model_facts("paper")
    files = export_files(
        load_controller_model("paper"),
        controller_defaults(load_scenario("line-circle")),
        "double",
        facts=facts,
    )
    assert "| castor offset | r, the robot radius" in files["README.md"]
    assert "= this model's castor offset (eq. 4)" in files["fsmc_controller.h"]


@pytest.mark.parametrize("name", shipped_models())
def test_the_facts_read_off_the_functions_are_the_model_files(name):
    spec = load_model(name)
    facts = model_facts(name)
    assert (facts.scheme, facts.order) == (spec.scheme, spec.order)
    assert facts.castor_offset == spec.castor_offset
    assert facts.parameter_variation == spec.parameter_variation
    assert facts.disturbance == spec.disturbance
    assert facts.lateral_damping == spec.lateral_damping
    assert facts.source_sha256 == spec.sha256


def test_the_facts_of_a_model_file_are_its_own(castor):
    facts = model_facts(castor)
    assert (facts.castor_offset, facts.disturbance, facts.parameter_variation) == (
        0.07,
        "none",
        False,
    )

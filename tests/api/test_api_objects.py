"""The Python API takes the objects it returns: ``export_c`` accepts a ``Scenario`` of
``load_scenario``/``override_scenario`` (its gains become the export's defaults) and
refuses any other object with a ``FormationError`` naming what it takes; a scenario value
the model ignores is a ``UserWarning``; ``docs/api.md`` lists the variants and backends the
code has."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest

from runtime import api as rt
from runtime.base.errors import FormationError
from runtime.control.sliding_mode import VARIANTS
from runtime.sim.simulate import BACKENDS

ROOT = Path(__file__).resolve().parents[2]


def test_export_c_takes_a_scenario_object(tmp_path):
    sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=2)
    res = rt.export_c(tmp_path / "fsmc", scenario=sc, verify=False)
    assert res.scenario == "line-circle"
    assert "fsmc_controller.c" in res.files


@pytest.mark.parametrize("bad", [3, 2.5, object(), ["line-circle"]])
def test_export_c_refuses_other_objects_in_words(tmp_path, bad):
    with pytest.raises(FormationError, match=r"scenario must be a Scenario"):
        rt.export_c(tmp_path / "fsmc", scenario=bad, verify=False)
    with pytest.raises(FormationError, match=r"model must be a shipped model's name"):
        rt.export_c(tmp_path / "fsmc", model=bad, verify=False)
    assert not (tmp_path / "fsmc").exists()


def test_a_value_the_model_ignores_is_a_warning(tmp_path):
    model = tmp_path / "nodist.toml"
    text = (ROOT / "derive" / "models" / "paper.toml").read_text()
    model.write_text(
        text.replace('name = "paper"', 'name = "nodist"').replace(
            'disturbance = "additive"', 'disturbance = "none"'
        )
    )
    from runtime.cli.models import resolve

    ref = resolve(model)  # generated into the cache
    sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=0.01)
    import dataclasses

    sc = dataclasses.replace(sc, model=str(ref.folder))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rt.compare(sc, ("ra-smc", "smc"))
    messages = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    assert len(messages) == 1, messages  # once per call, not once per controller
    assert 'has disturbance = "none": it is ignored' in messages[0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rt.simulate_scenario(rt.override_scenario(rt.load_scenario("line-circle"), duration=0.01))
    assert not [w for w in caught if "ignored" in str(w.message)]


def test_docs_api_lists_the_variants_and_backends_of_the_code():
    doc = " ".join((ROOT / "docs" / "api.md").read_text(encoding="utf-8").split())
    found = re.search(r"`VARIANTS` \(([^)]*)\) and `BACKENDS` \(([^)]*)\)", doc)
    assert found, "docs/api.md names the constants and their values"
    listed = [[w.strip(" `") for w in group.split(",")] for group in found.groups()]
    assert listed == [list(VARIANTS), list(BACKENDS)]

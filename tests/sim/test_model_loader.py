"""One model loader: a reference resolves and loads once per process, and is handed down."""

from __future__ import annotations

import os
import shutil

from runtime.base.paths import model_dir
from runtime.model import loader
from runtime.model.loader import load_model
from runtime.model.reference import resolve_model
from runtime.scenario.spec import load_scenario
from runtime.sim.plan import make_plan
from runtime.sim.simulate import with_overrides


def test_a_reference_is_loaded_once_and_by_any_of_its_names():
    first = load_model("paper")
    assert load_model("paper") is first
    assert load_model(resolve_model("paper")) is first  # the same folder, unchanged
    assert first.paper_kind and first.model_functions is first.model_functions
    assert load_model("kinematic").order == 1 and load_model("l-l").scheme == "l-l"


def test_plans_resolve_and_load_nothing_again(monkeypatch):
    sc = with_overrides(load_scenario("ll-triangle"), duration=0.01)
    make_plan(sc, "ra-smc")  # loads paper and l-l once
    calls = []
    monkeypatch.setattr(loader, "load_scheme_functions", lambda ref: calls.append(ref))
    monkeypatch.setattr(loader, "resolve_model", lambda *a, **k: calls.append(a))
    for variant in ("ra-smc", "smc", "ra-smc-sat", "ra-smc-ff"):
        plan = make_plan(sc, variant)
        assert plan.models.ll is not None and plan.models.ll.scheme == "l-l"
    assert calls == []


def test_a_folder_changed_on_disk_is_loaded_again(tmp_path):
    folder = tmp_path / "paper"
    shutil.copytree(model_dir("paper"), folder)
    first = load_model(folder)
    assert load_model(folder) is first
    casadi = folder / "casadi"
    st = os.stat(casadi)
    os.utime(casadi, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    assert load_model(folder) is not first

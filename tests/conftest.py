"""Session fixtures: the expensive results several test files share, each computed once.

- ``derivations``: for the model files paper, l-l and kinematic, the SymPy derivation of
  eq. (7) (:func:`derive.formation.derive`), Remark 4 (:func:`derive.remark4.analyse`) and
  the whole audit of ``formation check`` (:class:`derive.check.CheckResult`), each built on
  first use.
- ``paper_functions``: the CasADi Functions of ``generated/paper/`` the runtime loads.
- ``paper_run``: Python-backend simulations of the paper's scenarios (§4), by scenario,
  controller variant and duration.

What these return is shared by every test of the session: tests read it, never modify it.
The ``slow`` marker (registered in pyproject.toml) tags the long variants of a behaviour
that a test of the default run also covers: ``make test`` and ``make test-fast`` skip
them, ``make bench`` runs them.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import pytest

from derive.check import CheckResult, check_model
from derive.formation import FormationModel, derive
from derive.model_file import load_model
from derive.remark4 import Remark4, analyse
from runtime.model.functions import ModelFunctions, load_model_functions
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import Run, simulate, with_overrides

MODELS = ("paper", "l-l", "kinematic")


class Derivations:
    """Derived models, their Remark 4 and their ``formation check`` audit, cached by name."""

    def __init__(self) -> None:
        self._models: dict[str, FormationModel] = {}
        self._remarks: dict[str, Remark4] = {}
        self._checks: dict[str, CheckResult] = {}

    def model(self, name: str) -> FormationModel:
        """``derive(load_model(name))``: G, L, F, P of eq. (7)."""
        if name not in self._models:
            self._models[name] = derive(load_model(name))
        return self._models[name]

    def remark4(self, name: str) -> Remark4:
        """``analyse(model)``: det G, where G is singular, G^{-1} (Remark 4)."""
        if name not in self._remarks:
            self._remarks[name] = analyse(self.model(name))
        return self._remarks[name]

    def check(self, name: str) -> CheckResult:
        """What :func:`derive.check.run_check` returns, from the cached derivation and
        Remark 4 (test_check_cli compares it with the output of ``formation check``)."""
        if name not in self._checks:
            self._checks[name] = check_model(self.model(name), self.remark4(name))
        return self._checks[name]


@pytest.fixture(scope="session")
def derivations() -> Derivations:
    return Derivations()


@pytest.fixture(scope="session")
def paper_functions() -> ModelFunctions:
    return load_model_functions("paper")


@pytest.fixture(scope="session")
def paper_run(paper_functions: ModelFunctions) -> Callable[..., Run]:
    """``paper_run(scenario, variant, duration=None)``: the Python backend's run, with the
    scenario's own duration (20 s) unless ``duration`` is given."""

    @functools.cache
    def run(name: str, variant: str, duration: float | None = None) -> Run:
        sc = with_overrides(load_scenario(name), duration=duration)
        return simulate(sc, variant, paper_functions, progress=False)

    return run

"""The Python API's examples, run: every public function of :mod:`runtime.api` and
:mod:`derive.api` has a numpydoc Examples section, and each runs as a doctest (the
outputs are the real results: a changed number fails the test)."""

from __future__ import annotations

import doctest
import importlib
import inspect
import subprocess
import sys

import pytest

import derive
import runtime

#: Long examples (a whole derivation and audit, a generation, a cluster, every figure)
#: whose function the default run tests on its own; they run in make bench.
SLOW = {
    "runtime.api.run_campaign",  # a local Dask cluster: tests/campaign/
    "derive.api.check_model",  # tests/derive/test_check_cli.py
    "derive.api.generate_model",  # tests/derive/test_generate_cli.py
    "derive.api.check_generated",  # tests/derive/test_generate_cli.py
    "runtime.api.plot",  # the figures: tests/runtime/test_metrics.py
}

MODULES = ("runtime.api", "derive.api")


def _tests() -> list[doctest.DocTest]:
    finder = doctest.DocTestFinder(exclude_empty=False)
    out = []
    for name in MODULES:
        out += [t for t in finder.find(importlib.import_module(name)) if t.examples]
    return out


TESTS = {t.name: t for t in _tests()}


def _param(name: str):
    return pytest.param(name, marks=pytest.mark.slow) if name in SLOW else name


@pytest.mark.parametrize("name", [_param(n) for n in sorted(TESTS)])
def test_example_runs(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("FORMATION_DATA", str(tmp_path / "data"))
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    test = TESTS[name]
    runner.run(test, out=lambda s: print(s, end=""))
    result = runner.summarize(verbose=False)
    assert result.attempted > 0
    assert result.failed == 0, f"{name}: {result.failed} example(s) failed (output above)"


@pytest.mark.parametrize("package", [runtime, derive])
def test_every_public_function_has_a_numpydoc_example(package):
    api = importlib.import_module(f"{package.__name__}.api")
    assert package.__doc__ and api.__doc__ and f"{package.__name__}.api" in package.__doc__
    functions = [n for n in api.__all__ if inspect.isfunction(getattr(api, n))]
    assert len(functions) >= 7
    for n in functions:
        doc = inspect.getdoc(getattr(api, n)) or ""
        assert "Examples\n--------" in doc and ">>> " in doc, n
        assert "Returns\n-------" in doc, n
        assert f"{api.__name__}.{n}" in TESTS, n


@pytest.mark.parametrize("api", ["runtime.api", "derive.api"])
def test_every_exported_name_resolves(api):
    module = importlib.import_module(api)
    assert all(hasattr(module, n) for n in module.__all__)


def test_light_imports_stay_light():
    """``import runtime.base.errors``, ``import runtime`` and ``import derive`` execute the
    packages' ``__init__``, which import nothing of the project (every module runs its
    package's ``__init__`` first: importing the API there would be an import cycle), and
    load neither CasADi, SymPy nor matplotlib."""
    code = (
        "import sys, runtime, derive\n"
        "own = sorted(m for m in sys.modules if m.startswith(('runtime.', 'derive.')))\n"
        "import runtime.base.errors\n"
        "heavy = [m for m in ('casadi', 'sympy', 'matplotlib') if m in sys.modules]\n"
        "print(own, heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[] []"

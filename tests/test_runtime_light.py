"""The simulator stays light: a whole ``formation simulate`` run never imports SymPy or Jinja2.

tests/test_scenario.py checks that importing the runtime's leaf modules stays light; this
goes further: the runner, the sub-command, the results writer, and a real 0.1 s run of
line-circle (all controllers, logs and metrics written). Each case runs in a fresh
interpreter, so nothing imported by other tests can hide an import.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("sympy", "jinja2")

RUN = """
import argparse, json, sys
from pathlib import Path
import runtime.simulate, runtime.cli.simulate, runtime.results
out = Path(sys.argv[1])
{call}
print(json.dumps({{"rc": rc, "heavy": sorted(m for m in {heavy!r} if m in sys.modules),
                   "pyplot": "matplotlib.pyplot" in sys.modules}}))
"""

#: ``formation simulate`` through the sub-command module itself.
SUBCOMMAND = """
p = argparse.ArgumentParser()
runtime.cli.simulate.add_arguments(p)
args = p.parse_args(["line-circle", "--duration", "0.1", "--no-figures", "--out", str(out)])
rc = runtime.cli.simulate.run(args)
"""

#: ``formation simulate`` through the CLI entry point (what the console script runs).
CLI = """
from runtime.cli import main
rc = main(["simulate", "line-circle", "--duration", "0.1", "--no-figures", "--out", str(out)])
"""


def _run(call: str, out) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    code = RUN.format(call=call.strip(), heavy=HEAVY)
    proc = subprocess.run(
        [sys.executable, "-c", code, str(out)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rc"] == 0
    assert {p.name for p in out.iterdir()} >= {
        "log-ra-smc.npz", "log-smc.npz", "log-ra-smc-sat.npz", "metrics.json",
    }  # fmt: skip
    return result


def test_simulate_subcommand_never_imports_sympy_or_jinja2(tmp_path):
    result = _run(SUBCOMMAND, tmp_path)
    assert result["heavy"] == []
    assert result["pyplot"] is False  # --no-figures: not even matplotlib's pyplot


def test_formation_simulate_cli_never_imports_sympy_or_jinja2(tmp_path):
    result = _run(CLI, tmp_path)
    assert result["heavy"] == []


#: ``--backend c`` twice into one fresh cache: the first run renders and compiles.
C_BACKEND = """
from runtime.cli import main
rc = main(["simulate", "line-circle", "--duration", "0.1", "--no-figures", "--backend", "c",
           "--out", str(out)])
"""


@pytest.mark.slow
def test_c_backend_from_the_cache_never_imports_sympy_or_jinja2(tmp_path, monkeypatch):
    """A cache miss renders the exported controller (runtime.export: Jinja2); a hit
    loads the compiled library and nothing of the derive side."""
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    first = _run(C_BACKEND, tmp_path / "first")
    assert first["heavy"] == ["jinja2"]  # it really rendered, and derived nothing
    again = _run(C_BACKEND, tmp_path / "again")
    assert again["heavy"] == [] and again["pyplot"] is False
    assert len(list((tmp_path / "cache").iterdir())) == 1

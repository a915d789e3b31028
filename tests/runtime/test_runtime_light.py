"""The simulator stays light: a whole ``formation simulate`` run never imports SymPy or Jinja2.

tests/runtime/test_scenario.py checks that importing the runtime's leaf modules stays light; this
goes further: the runner, the sub-command, the results writer, and a real 0.1 s run of
line-circle (all controllers, logs and metrics written), the C backend from a cold and a
warm cache, and ``simulate --backend python``, ``simulate --backend c`` and ``export-c`` one
after the other. Each case runs in a fresh interpreter, so nothing imported by other tests
can hide an import. tests/tool/test_architecture.py checks the same on the source: no module
outside derive/ and runtime/cli imports SymPy.
"""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("sympy", "jinja2")

RUN = """
import argparse, json, sys
from pathlib import Path
import runtime.sim.simulate, runtime.cli.simulate, runtime.results.write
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


def test_c_backend_from_the_cache_never_imports_sympy_or_jinja2(tmp_path, monkeypatch):
    """A cache miss renders the exported controller (runtime.export: Jinja2); a hit
    loads the compiled library and nothing of the derive side."""
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    first = _run(C_BACKEND, tmp_path / "first")
    assert first["heavy"] == ["jinja2"]  # it really rendered, and derived nothing
    again = _run(C_BACKEND, tmp_path / "again")
    assert again["heavy"] == [] and again["pyplot"] is False
    assert len(list((tmp_path / "cache").iterdir())) == 1


#: the three product commands, one after the other, in one interpreter: which heavy
#: modules each has loaded once it returns.
PRODUCT = """
import json, sys
from pathlib import Path
from runtime.cli import main
out = Path(sys.argv[1])
seen = {{}}
for name, argv in [
    ("python", ["simulate", "line-circle", "--duration", "0.1", "--no-figures",
                "--backend", "python", "--out", str(out / "python")]),
    ("c", ["simulate", "line-circle", "--duration", "0.1", "--no-figures",
           "--backend", "c", "--out", str(out / "c")]),
    ("export-c", ["export-c", "--out", str(out / "export")]),
]:
    rc = main(argv)
    seen[name] = {{"rc": rc, "heavy": sorted(m for m in sys.modules
                                             if m.split(".")[0] in {heavy!r})}}
print(json.dumps(seen))
"""


def test_the_product_never_reaches_sympy_at_run_time(tmp_path, monkeypatch):
    """``formation simulate`` on both backends and ``formation export-c`` in one fresh
    interpreter, through :func:`runtime.cli.main`: no SymPy module is ever loaded (the
    static side of this is tests/tool/test_architecture.py)."""
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    code = PRODUCT.format(heavy=("sympy",))
    proc = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    seen = json.loads(proc.stdout.strip().splitlines()[-1])
    assert seen == {name: {"rc": 0, "heavy": []} for name in ("python", "c", "export-c")}
    assert (tmp_path / "python" / "log-ra-smc.npz").is_file()
    assert (tmp_path / "c" / "log-ra-smc.npz").is_file()
    assert (tmp_path / "export" / "fsmc_controller.c").is_file()

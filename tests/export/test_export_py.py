"""``formation export-py``: the NumPy module against the CasADi step, bit for bit.

The golden test runs each shipped model's closed loop (the Python backend's run of its
golden scenario) through both the exported module's ``Controller.step`` and the Python
reference of ``fsmc_step`` (CasADi: :func:`runtime.export.reference.fsmc_reference_step`,
every scheme and order) and holds ``u``, ``s``, ``d_hat``, the codes and the final
``Theta`` to 1e-12.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from runtime.base.errors import FormationError
from runtime.export.export import resolve_controller
from runtime.export.golden import closed_loop_inputs, golden_vectors, open_loop_inputs
from runtime.export.py_export import export_py, load_module
from runtime.export.py_printer import python_function
from runtime.fsmc.model import scheme_of

SHIPPED = ("paper", "paper-damped", "kinematic", "l-l")
TOL = 1e-12


def _module(tmp: Path, model: str):
    res = export_py(tmp / model, model=model)
    return load_module(tmp / model / f"{res.module}.py")


def _replay(mod, golden) -> float:
    """The largest difference of the module's steps from the golden vectors."""
    ctrl = mod.Controller()
    inp = golden.inputs
    ui = inp.leader_inputs
    worst = 0.0
    for k in range(inp.n_steps):
        res = ctrl.step(inp.leader[k], inp.follower[k], inp.desired[k], ui[k])
        assert res.code == golden.codes[k], k
        if res.code == 0:
            for got, want in (
                (res.u, golden.u[k]),
                (res.s, golden.s[k]),
                (res.d_hat, golden.d_hat[k]),
            ):
                worst = max(worst, float(np.max(np.abs(got - want))))
    return max(worst, float(np.max(np.abs(ctrl.theta - golden.theta))))


@pytest.mark.timeout(120)
@pytest.mark.parametrize("model", SHIPPED)
def test_numpy_module_equals_the_casadi_step_over_a_closed_loop(tmp_path: Path, model: str) -> None:
    mod = _module(tmp_path, model)
    _, _, fns, defaults = resolve_controller(model, None)
    extended = scheme_of(fns.relative_state).extended
    golden = golden_vectors(defaults, fns, 300, source=None if extended else closed_loop_inputs)
    assert np.all(golden.codes == 0)
    assert np.max(np.abs(golden.theta)) > 1.0  # the adaptation moved Theta: a real test
    assert _replay(mod, golden) <= TOL


@pytest.mark.timeout(120)
@pytest.mark.parametrize("variant", ["smc", "ra-smc-sat", "ra-smc-ff"])
def test_every_variant_is_printed(tmp_path: Path, variant: str) -> None:
    """The other variants (scenario copies with the variant) over the open-loop inputs,
    whose psi error crosses +-pi."""
    _, _, fns, defaults = resolve_controller("paper", None)
    golden = golden_vectors(defaults, fns, 150, variant=variant, source=open_loop_inputs)
    scenario = tmp_path / "variant.toml"
    text = Path("runtime/scenarios/line-circle.toml").read_text(encoding="utf-8")
    scenario.write_text(text + f'\n[controller]\nvariant = "{variant}"\n', encoding="utf-8")
    res = export_py(tmp_path / "out", model="paper", scenario=scenario)
    mod = load_module(tmp_path / "out" / f"{res.module}.py")
    assert mod.VARIANT == variant
    assert _replay(mod, golden) <= TOL


@pytest.mark.timeout(60)
def test_refusals_return_the_codes_of_fsmc_step(tmp_path: Path) -> None:
    from runtime.export.reference import fsmc_reference_step

    mod = _module(tmp_path, "paper")
    _, _, fns, defaults = resolve_controller("paper", None)
    leader = np.array([0.5, 0.0, np.pi / 2, 0.0, 0.5, 1.0])
    follower = np.array([0.8, -0.4, 0.0, 0.0, 0.0, 0.0])
    theta = np.zeros((defaults.fuzzy.n_rules, 2))
    cases = {
        "nan state": (np.r_[np.nan, leader[1:]], follower, [0.13, 1.5]),
        "bad desired": (leader, follower, [0.01, 1.5]),
        "too close": (leader, np.array([0.47, 0.0, 0.0, 0.0, 0.0, 0.0]), [0.13, 1.5]),
        "fine": (leader, follower, [0.13, 1.5]),
    }
    for name, (lead, fol, des) in cases.items():
        want = fsmc_reference_step(lead, fol, np.asarray(des), theta, defaults, fns)
        got = mod.Controller().step(lead, fol, des)
        assert got.code == want.code, name
        assert mod.CODES[got.code].startswith("FSMC_")
    assert {mod.Controller().step(*c).code for c in cases.values()} == {0, 4, 5, 8}


def test_the_module_needs_numpy_only(tmp_path: Path) -> None:
    res = export_py(tmp_path / "k", model="kinematic")
    code = (
        "import sys; sys.path.insert(0, '.')\n"
        "sys.modules['casadi'] = None; sys.modules['runtime'] = None\n"
        f"import {res.module} as m\n"
        "r = m.Controller().step([0.5, 0.0, 1.57], [0.2, -0.3, 0.0], [0.25, 1.57])\n"
        "print(r.code, len(r.u))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-I", "-c", code], cwd=tmp_path / "k", capture_output=True,
        text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["0", "2"]


def test_names_that_would_clash_are_refused() -> None:
    import casadi as ca

    x = ca.SX.sym("x")
    for bad in ("w3", "lambda", "np", "_flat"):
        f = ca.Function("f", [x], [2 * x], [bad], ["y"])
        with pytest.raises(FormationError, match="cannot name"):
            python_function(f, "f", "doc")
    with pytest.raises(FormationError, match="cannot name"):
        python_function(ca.Function("f", [x], [x], ["x"], ["y"]), "import os", "doc")


def test_ieee_results_where_python_would_raise(tmp_path: Path) -> None:
    import casadi as ca

    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function(
        "f",
        [x, y],
        [ca.vertcat(x / y, ca.sqrt(y - 1), ca.exp(x * 1e3), ca.sign(y), ca.fmin(x, y))],
        ["x", "y"],
        ["out"],
    )
    ns: dict = {}
    from runtime.export.py_printer import CONVERSIONS, HELPERS

    exec(
        "import math\nimport numpy as np\n" + HELPERS + CONVERSIONS + python_function(f, "g", "d"),
        ns,
    )  # noqa: S102 -- our own printed code
    for args in ((1.0, 0.0), (-1.0, 0.0), (0.0, 0.0), (2.0, 3.0), (np.nan, 1.0)):
        want = np.array(f(*args), dtype=float).ravel()
        got = ns["g"](*args)
        np.testing.assert_array_equal(got, want)

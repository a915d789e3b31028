"""formation export-fmu: the controller and plant FMUs (FMI 2.0 and 3.0) under fmpy.

The FMUs are built once per session (:func:`fmus`); fmpy validates them, instantiates
and steps them with their defaults, closes line-circle's loop through them (against the
Python backend's run of ``formation simulate``), and sees their errors through FMI.
"""

from __future__ import annotations

import importlib.util
import math
import shutil
import subprocess
import sys
import zipfile
from ctypes import byref
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from runtime.base.errors import FormationError
from runtime.control.sliding_mode import VARIANTS
from runtime.export.fmu import export_fmu
from runtime.export.fmu.headers import header_dir, platform_folder
from runtime.scenario.spec import load_scenario

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location(
    "fmi_closed_loop", ROOT / "docs" / "examples" / "fmi_closed_loop.py"
)
assert _spec is not None and _spec.loader is not None
master = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(master)


@pytest.fixture(scope="session")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], Path]:
    """``{(kind, fmi): path}``: the controller FMU of the paper's model (line-circle's
    gains) and line-circle's plant FMU, for FMI 2 and 3."""
    root = tmp_path_factory.mktemp("fmus")
    small = root / "small-grid.toml"
    text = (ROOT / "runtime" / "scenarios" / "line-circle.toml").read_text(encoding="utf-8")
    small.write_text(
        text.replace('name = "line-circle"', 'name = "small-grid"')
        + "\n[fuzzy]\ncentres = [-1.0, 0.0, 1.0]\nwidths = 0.6\n",
        encoding="utf-8",
    )
    out = {}
    for fmi in (2, 3):
        out["controller", fmi] = export_fmu(root / f"controller{fmi}", fmi=fmi).fmu
        out["plant", fmi] = export_fmu(root / f"plant{fmi}", fmi=fmi, plant="line-circle").fmu
        out["small", fmi] = export_fmu(root / f"small{fmi}", fmi=fmi, scenario=small).fmu
    return out


def _team() -> list[dict]:
    sc = load_scenario("line-circle")
    return [{"id": f.id, "leader": f.leader, "desired": list(f.desired)} for f in sc.followers]


@pytest.mark.timeout(300)
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize(
    "kind",
    [
        "small",  # the controller on a 3-level FIS: fmpy checks each of 1332 names in ~8 ms
        "plant",
        pytest.param("controller", marks=pytest.mark.slow),
    ],
)
def test_the_fmus_validate_and_step_with_their_defaults(fmus, kind, fmi):
    path = fmus[kind, fmi]
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == f"{fmi}.0"
    assert md.defaultExperiment.stepSize == "0.001"
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    ident = md.coSimulation.modelIdentifier
    assert f"binaries/{platform_folder(fmi)}/{ident}.so" in names
    assert {f"sources/{ident}.c", "sources/Makefile"} <= names
    assert ("sources/buildDescription.xml" in names) == (fmi == 3)
    # no FMI header travels with the FMU: it is built against fmpy's
    assert not any(n.endswith(("Functions.h", "TypesPlatform.h", "PlatformTypes.h")) for n in names)
    s = master.Slave(path, "defaults")
    s.initialize()
    s.step(0.0, 0.001)
    s.step(0.001, 0.001)
    assert s.get_int("status") == 0
    if kind != "plant":
        u = s.get(s.refs("u", 2))
        assert np.all(np.isfinite(u)) and np.any(u != 0.0)
        assert s.get([s.vr["l"]])[0] == pytest.approx(math.hypot(0.3, -0.4), abs=0.06)
    else:
        x = s.get(s.refs("robot_2.x", 6))
        assert x[0] == pytest.approx(0.8, abs=1e-3) and np.any(x[3:] != 0.0)
    s.close()


def test_the_controller_fmu_has_the_variables_of_the_issue(fmus):
    md = fmpy.read_model_description(str(fmus["controller", 2]))
    by = {v.name: v for v in md.modelVariables}
    for name in ("leader[6]", "follower[6]", "desired[2]", "leader_input[2]"):
        assert by[name].causality == "input"
    for name in ("u[2]", "s[2]", "l", "psi", "d_hat[2]", "status"):
        assert by[name].causality == "output"
    for name in ("lambda[1]", "kappa[2]", "eta[1]", "gamma[2]", "sigma", "bound", "adaptation",
                 "Theta0[625,2]"):  # fmt: skip
        assert (by[name].causality, by[name].variability) == ("parameter", "tunable")
    assert by["kappa[2]"].start == "15.0" and by["T"].variability == "fixed"


@pytest.mark.timeout(300)
@pytest.mark.parametrize("fmi", [2, 3])
def test_the_closed_loop_through_the_fmus_is_formation_simulate(fmus, paper_run, fmi):
    """line-circle, 2 s, ra-smc: the controller FMU per follower and the plant FMU under
    fmpy give the Python backend's l and psi to 1e-9 (they share every operation)."""
    out = master.closed_loop(
        fmus["controller", fmi], fmus["plant", fmi], _team(), 2.0, VARIANTS.index("ra-smc")
    )
    log = paper_run("line-circle", "ra-smc", 2.0).log
    assert out["l"].shape == log.l.shape == (2000, 2)
    assert np.max(np.abs(out["l"] - log.l)) <= 1e-9
    assert np.max(np.abs(out["psi"] - log.psi)) <= 1e-9
    assert np.max(np.abs(out["u"] - log.u)) <= 1e-9 * (1 + np.max(np.abs(log.u)))
    # not a loop that stands still: the followers move from x^0 onto x^d
    assert abs(out["l"][0, 0] - 0.5) < 0.05 and abs(out["l"][-1, 0] - 0.13) < 0.01


@pytest.mark.timeout(300)
def test_the_fmu_rebuilt_from_its_sources_with_gcc_behaves_the_same(fmus, tmp_path):
    path = fmus["controller", 2]
    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(unzipped)
    binary = unzipped / "binaries" / platform_folder(2) / "fsmc_paper.so"
    original = binary.read_bytes()
    binary.unlink()
    proc = subprocess.run(
        ["make", "-C", str(unzipped / "sources"), f"FMI_HEADERS={header_dir(2)}",
         f"OUT={binary}", "CC=gcc"],
        capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "-std=c99 -pedantic -Wall -Wextra -Werror" in proc.stdout
    assert binary.is_file() and binary.stat().st_size > 0
    team = _team()
    rebuilt = master.Slave(path, "rebuilt", str(unzipped))
    rebuilt.close()
    shutil.copy(binary, tmp_path / "rebuilt.so")
    assert len(original) > 0

    def run(unzip: str | None) -> np.ndarray:
        ctrl = master.Slave(path, "c", unzip)
        ctrl.initialize()
        ctrl.set(ctrl.refs("leader", 6), [0.5, 0.0, math.pi / 2, 0.0, 0.5, 1.0])
        ctrl.set(ctrl.refs("desired", 2), team[0]["desired"])
        us = []
        for n in range(50):
            ctrl.set(ctrl.refs("follower", 6), [0.8 + 1e-3 * n, -0.4, 0.0, 0.0, 0.0, 0.0])
            ctrl.step(n * 1e-3, 1e-3)
            us.append(ctrl.get(ctrl.refs("u", 2)))
        ctrl.close()
        return np.array(us)

    assert np.array_equal(run(str(unzipped)), run(None))


class _Log:
    """An instance with its log messages kept."""

    def __init__(self, path: Path, fmi: int) -> None:
        self.messages: list[str] = []
        self.slave = master.Slave.__new__(master.Slave)
        md = fmpy.read_model_description(str(path))
        s = self.slave
        s.fmi3 = fmi == 3
        s.unzipped = fmpy.extract(str(path))
        s.vr = {v.name: v.valueReference for v in md.modelVariables}
        s.step_size = 1e-3
        if fmi == 2:
            from fmpy.fmi2 import (
                FMU2Slave,
                addLoggerProxy,
                defaultCallbacks,
                fmi2CallbackFunctions,
                fmi2CallbackLoggerTYPE,
            )

            s.fmu = FMU2Slave(guid=md.guid, unzipDirectory=s.unzipped,
                              modelIdentifier=md.coSimulation.modelIdentifier)  # fmt: skip
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(
                lambda env, name, status, cat, msg: self.messages.append(msg.decode())
            )
            cb.allocateMemory = defaultCallbacks.allocateMemory
            cb.freeMemory = defaultCallbacks.freeMemory
            addLoggerProxy(byref(cb))
            self._cb = cb
            s.fmu.instantiate(callbacks=cb)
        else:
            from fmpy.fmi3 import FMU3Slave

            s.fmu = FMU3Slave(guid=md.guid, unzipDirectory=s.unzipped,
                              modelIdentifier=md.coSimulation.modelIdentifier)  # fmt: skip
            s.fmu.instantiate(
                logMessage=lambda env, status, cat, msg: self.messages.append(msg.decode())
            )

    def refused(self, call, *args) -> str:
        before = len(self.messages)
        with pytest.raises(FMICallException):
            call(*args)
        assert len(self.messages) > before, "refused without a message"
        return self.messages[-1]


@pytest.mark.timeout(300)
@pytest.mark.parametrize("fmi", [2, 3])
def test_errors_come_through_fmi_with_a_message(fmus, fmi):
    log = _Log(fmus["controller", fmi], fmi)
    s = log.slave
    lam = s.refs("lambda", 2)
    msg = log.refused(s.set, lam[:1], [-1.0])
    assert "lambda[1]" in msg and "outside its range" in msg
    assert s.get(lam[:1])[0] == 2.3  # unchanged
    assert "not a finite number" in log.refused(s.set, [s.vr["sigma"]], [math.nan])
    assert "variant" in log.refused(s.set_int, "variant", 7)
    s.initialize()
    assert "fixed parameter" in log.refused(s.set, [s.vr["T"]], [0.002])
    s.step(0.0, 1e-3)
    good = s.get(s.refs("follower", 6))
    # a non-finite input: refused, nothing written, the status output says why
    u = s.get(s.refs("u", 2))
    s.set(s.refs("leader", 6)[:1], [math.nan])
    assert "refused the inputs" in log.refused(s.step, 1e-3, 1e-3)
    assert s.get_int("status") == 4 and np.array_equal(s.get(s.refs("u", 2)), u)
    # a singular state: the follower's castor on the leader's centre (l <= r)
    s.set(s.refs("leader", 6), [*good[:3], 0.0, 0.0, 0.0])
    assert "fsmc_step refused" in log.refused(s.step, 1e-3, 1e-3)
    assert s.get_int("status") == 5
    assert "controller period" in log.refused(s.step, 1e-3, 2e-3)
    # a tunable gain, validated while stepping; the run goes on
    s.set(s.refs("kappa", 2)[:1], [6.0])
    s.set(s.refs("leader", 6), [0.5, 0.0, math.pi / 2, 0.0, 0.0, 0.0])
    s.step(1e-3, 1e-3)
    assert s.get_int("status") == 0
    s.close()


@pytest.mark.timeout(300)
@pytest.mark.parametrize("fmi", [2, 3])
def test_the_plant_fmu_refuses_a_non_finite_input(fmus, fmi):
    log = _Log(fmus["plant", fmi], fmi)
    s = log.slave
    s.initialize()
    s.set(s.refs("robot_3.u", 2), [0.0, math.inf])
    assert "robot_3.u[2]" in log.refused(s.step, 0.0, 1e-3)
    assert s.get_int("status") == 1
    x = s.get(s.refs("robot_1.x", 6))
    assert x[0] == 0.5  # the state is kept
    s.close()


def test_missing_or_foreign_headers_are_refused_in_one_line(tmp_path):
    with pytest.raises(FormationError, match="FMI 3 headers"):
        export_fmu(tmp_path / "x", fmi=3, headers=tmp_path)
    with pytest.raises(FormationError, match="--fmi must be 2 or 3"):
        export_fmu(tmp_path / "x", fmi=1)
    assert not (tmp_path / "x").exists()


@pytest.mark.timeout(300)
def test_the_full_controller_fmu_validates_in_fmi_2_and_3(fmus):
    """The paper's 5-level FIS (625 rules): 1332 variables, every name parsed by fmpy."""
    for fmi in (2, 3):
        assert validate_fmu(str(fmus["controller", fmi])) == []


test_the_full_controller_fmu_validates_in_fmi_2_and_3 = pytest.mark.slow(
    test_the_full_controller_fmu_validates_in_fmi_2_and_3
)


def test_names_reaching_the_xml_and_the_c_are_checked_and_escaped():
    import dataclasses
    import xml.etree.ElementTree as ET

    from runtime.export.fmu.package import plant_spec
    from runtime.export.fmu.render import check_identifier, fmu_files
    from runtime.export.fmu.variables import check_name

    for bad in ('robot_1.x"y', "a b", "x[0", "1x", "a/*b"):
        with pytest.raises(FormationError, match="structured FMI name"):
            check_name(bad)
    with pytest.raises(FormationError, match="C identifier"):
        check_identifier("plant-line circle")
    spec = plant_spec("line-circle", "formation export-fmu")
    odd = 'a "quoted" <b> & */ c\n-- d'
    spec = dataclasses.replace(spec, description=odd, source=f"scenario {odd!r}")
    files = fmu_files(spec, 2, header_dir(2), "formation export-fmu")
    root = ET.fromstring(files["modelDescription.xml"].encode())
    assert root.get("description") == odd
    c = files["sources/plant_line_circle.c"]
    head = c.split("#include", 1)[0]
    assert "*/ c" not in head.replace("*/\n", "") and "*\\/ c" in head


def test_export_fmu_refuses_a_folder_it_did_not_write_in_one_line(tmp_path, capsys):
    from runtime.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("user data\n")
    assert main(["export-fmu", "--plant", "line-circle", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "mine.txt" in err[0]
    assert (out / "mine.txt").read_text() == "user data\n"
    assert main(["export-fmu", "--plant", "line-circle", "--model", "paper",
                 "--out", str(tmp_path / "o2")]) == 2  # fmt: skip
    assert "--plant" in capsys.readouterr().err


def test_a_missing_fmpy_is_refused_in_one_line(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "fmpy", None)
    with pytest.raises(FormationError, match=r"pip install fmpy==\d[^\n]*--fmi-headers DIR$"):
        export_fmu(tmp_path / "x", fmi=2)
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("model", ["l-l", "kinematic"])
def test_any_scheme_and_order_exports_and_steps(model, tmp_path):
    """The l-l scheme (two reference robots) and a first-order model: each FMU validates,
    and steps from its defaults (ll-triangle's, line-circle's first follower at rest)."""
    path = export_fmu(tmp_path / model, fmi=3, model=model).fmu
    assert validate_fmu(str(path)) == []
    s = master.Slave(path, model)
    n = 12 if model == "l-l" else 3
    assert len(s.refs("leader", n)) == n
    s.initialize()
    s.step(0.0, s.step_size)
    assert s.get_int("status") == 0 and np.all(np.isfinite(s.get(s.refs("u", 2))))
    s.close()


@pytest.mark.slow
@pytest.mark.timeout(900)
@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy builds with CMake")
@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_rebuilds_the_binary_from_the_build_description(fmus, fmi, tmp_path):
    """fmpy's builder reads the SourceFiles (FMI 2) or sources/buildDescription.xml (FMI 3)
    and compiles them with CMake; the binary steps to the original's numbers."""
    from fmpy.build import build_platform_binary

    path = fmus["plant", fmi]
    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(unzipped)
    binary = unzipped / "binaries" / platform_folder(fmi) / "plant_line_circle.so"
    binary.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(str(unzipped), build_dir=str(tmp_path / "build"))
    assert binary.is_file()

    def states(unzip: str | None) -> np.ndarray:
        s = master.Slave(path, "p", unzip)
        s.initialize()
        s.set(s.refs("robot_2.u", 2), [0.3, -0.2])
        for n in range(20):
            s.step(n * 1e-3, 1e-3)
        x = s.get(s.refs("robot_2.x", 6))
        s.close()
        return x

    assert np.allclose(states(str(unzipped)), states(None), rtol=1e-12, atol=1e-15)

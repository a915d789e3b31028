"""``formation export-c`` itself: the follower controller (eq. 4-7, 11-21) as C in a folder.

The scenario gives ``fsmc_default_config`` (eq. 16, 20, 21 gains, eq. 12
memberships); the model, ``relative_state`` (eq. 4-6) and ``G^{-1}`` (eq. 7).
The folder is replaced as a whole (:mod:`runtime.base.owned_dir`): only when
its manifest says the tool wrote everything in it (or ``force``), only once
complete and, with ``verify``, once the export's own Makefile built it and its
self-test passed.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.base.owned_dir import owned_dir
from runtime.ccode.reals import check_real
from runtime.export.build import make
from runtime.export.render import export_files
from runtime.fsmc.defaults import ControllerDefaults, controller_defaults
from runtime.fsmc.model import ControllerModel, controller_model
from runtime.fsmc.struct_sizes import struct_sizes
from runtime.model.facts import facts_of, source_sha256
from runtime.model.functions import SchemeFunctions
from runtime.model.loader import load_model
from runtime.model.reference import ModelRef, resolve_model
from runtime.pil.firmware import check_target, firmware_files, missing_tools
from runtime.scenario.spec import Scenario, load_scenario


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_c` wrote."""

    out_dir: Path
    model: str
    scenario: str
    real: str
    files: tuple[str, ...]
    sizes: dict[str, int]
    verified: bool
    selftest_output: str


def export_c(
    out_dir: Path,
    *,
    model: str | Path | ModelRef | None = None,
    scenario: str | Path | Scenario | None = None,
    real: str = "double",
    verify: bool = True,
    command: str = "formation export-c",
    force: bool = False,
    target: str | None = None,
) -> ExportResult:
    """Write the export into ``out_dir`` (replaced as a whole, only when complete).

    ``out_dir`` must be new, empty or the tool's own (its manifest lists every
    file, unchanged); ``force`` replaces it anyway.

    ``scenario`` (a :class:`~runtime.scenario.spec.Scenario`, a name or a path; default
    ``line-circle``, ``ll-triangle`` for an l-l model) gives the defaults of
    ``fsmc_default_config``; ``model`` (a shipped name, a model file whose cache entry
    exists, a generated folder: :func:`runtime.model.reference.resolve_model`) defaults to the
    scenario's ``model`` and, when given, replaces it (the scenario's ``model_ll`` for an
    l-l model), as ``formation simulate --model`` does. Any scheme and order: an l-l or
    first-order model is exported as the paper's (:mod:`runtime.fsmc.model`), its golden
    vectors from the Python backend's closed loop of the scenario on that model
    (:func:`runtime.export.golden.closed_loop_inputs`). With ``verify``, the export
    is built with its own Makefile and its self-test run before the folder is swapped in.

    ``target`` (a board of :mod:`runtime.pil.machines`, e.g. ``mps2-an386``) adds the
    processor-in-the-loop firmware for it (:mod:`runtime.pil.firmware`; any scheme and
    order) and gives the Makefile's comment and the CMake toolchain file that core's
    flags; with ``verify`` the firmware is built too (image and host twin).
    """
    check_real(real)
    if target is not None:
        check_target(target, real)
    ref, funcs, fns, defaults = resolve_controller(model, scenario)
    sc = defaults.scenario
    facts = facts_of(funcs, ref.label, source_sha256(ref.folder), defaults.radius)
    output = ""
    with owned_dir(Path(out_dir), command=command, force=force) as tmp:
        files = export_files(fns, defaults, real, command=command, target=target, facts=facts)
        if target is not None:
            files.update(firmware_files(fns, defaults, target, real))
        for name, text in files.items():
            with open(tmp / name, "w", encoding="utf-8", newline="\n") as handle:
                handle.write(text)
        if verify:
            make(tmp, "selftest", build="build")
            output = _run_selftest(tmp / "build" / "fsmc_selftest")
            shutil.rmtree(tmp / "build")
            if target is not None:
                _build_firmware(tmp, target)
    sizes = struct_sizes(real, defaults.fuzzy.n_levels)
    return ExportResult(
        Path(out_dir), ref.label, sc.name, real, tuple(sorted(files)), sizes, verify, output
    )


def resolve_controller(
    model: str | Path | ModelRef | None, scenario: str | Path | Scenario | None
) -> tuple[ModelRef, SchemeFunctions, ControllerModel, ControllerDefaults]:
    """The model and the scenario defaults of an export (:func:`export_c`'s rules):
    ``scenario`` (a Scenario, a name or a path) defaults to ``line-circle``
    (``ll-triangle`` for an l-l model), ``model`` to the scenario's; a given model
    replaces the scenario's own (``model_ll`` for an l-l model), the pairing rule of
    ``formation simulate --model``; the scenario gives the gains either way. An l-l or
    first-order model's golden scenario is the given one with this model in its place.
    Any other kind of object is a :class:`FormationError` naming what is taken."""
    if model is not None and not isinstance(model, str | Path | ModelRef):
        raise FormationError(
            f"model must be a shipped model's name, a model file, a generated folder or a "
            f"ModelRef, not {type(model).__name__}"
        )
    if scenario is not None and not isinstance(scenario, str | Path | Scenario):
        raise FormationError(
            f"scenario must be a Scenario (load_scenario, override_scenario), a shipped "
            f"scenario's name or a scenario file, not {type(scenario).__name__}"
        )
    ref = resolve_model(model) if model is not None else None
    funcs = load_model(ref).functions if ref is not None else None
    ll = funcs is not None and funcs.scheme == "l-l"
    default_scenario = "ll-triangle" if ll else "line-circle"
    if isinstance(scenario, Scenario):
        sc = scenario
    else:
        sc = load_scenario(scenario if scenario is not None else default_scenario)
    if ref is None:
        ref = resolve_model(sc.model)
        funcs = load_model(ref).functions
    assert funcs is not None
    fns = controller_model(funcs)
    if (funcs.scheme, funcs.order) != ("l-psi", 2):
        # the golden run's team: the scenario with this model in its place
        if ll:
            sc = dataclasses.replace(sc, model_ll=_model_key(ref))
        else:
            sc = dataclasses.replace(sc, model=_model_key(ref))
    return ref, funcs, fns, controller_defaults(sc, ll=ll)


def _build_firmware(folder: Path, target: str) -> None:
    """Build the firmware image and its host twin with ``firmware.mk`` (then remove them)."""
    missing = missing_tools()
    if missing:
        raise FormationError(
            f"verifying the firmware needs {', '.join(missing)} ('make toolchains'), "
            "or export with --no-verify"
        )
    proc = subprocess.run(
        ["make", "-s", "-C", str(folder), "-f", "firmware.mk", "all", "host"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if proc.returncode != 0:
        out = (proc.stderr + proc.stdout).strip().splitlines() or ["(no output)"]
        raise FormationError(f"the firmware did not build: {out[0]}")
    for build in (check_target(target, "float").build_dir, "build-pil-host"):
        shutil.rmtree(folder / build, ignore_errors=True)


def _model_key(ref: ModelRef) -> str:
    """What a scenario's model key holds for ``ref``: the shipped name, else its path."""
    if ref.kind == "shipped":
        return ref.name
    return str(ref.source if ref.source is not None else ref.folder)


def _run_selftest(exe: Path) -> str:
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        raise FormationError(f"self-test failed: {selftest_failures(proc.stdout + proc.stderr)}")
    return proc.stdout


def selftest_failures(output: str) -> str:
    """The failing checks of a self-test's output, each in full with its detail line
    (``name: got ..., expected ...``), and the count: one line."""
    lines = [ln.strip() for ln in output.splitlines() if ln.strip()]
    details = {ln.partition(":")[0]: ln for ln in lines if ": got " in ln}
    failed = [ln.removeprefix("FAIL ") for ln in lines if ln.startswith("FAIL ")]
    parts = [details.get(name, name) for name in failed]
    summary = next((ln for ln in reversed(lines) if ln.startswith("selftest:")), "")
    if not parts:
        return summary or (lines[-1] if lines else "no output")
    return f"{summary.removeprefix('selftest: ')}: " + "; ".join(parts)

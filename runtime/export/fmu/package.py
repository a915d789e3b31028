"""``formation export-fmu``: render, build and zip an FMU into an owned folder.

:func:`export_fmu` writes ``<out>/<modelIdentifier>.fmu``: the controller of one
follower (``fsmc_<model>``: :mod:`runtime.export.fmu.controller`) or, with
``plant``, the team of a scenario (``plant_<scenario>``: :mod:`runtime.export.fmu.plant`).
The FMU holds ``modelDescription.xml``, ``sources/`` (the C, a Makefile and, for FMI 3,
``buildDescription.xml``) and ``binaries/<platform>/<modelIdentifier>.so`` (``.dylib``,
``.dll``), built here by ``sources/Makefile`` with gcc against the FMI headers of the installed fmpy
(or ``headers``). The folder is replaced as a whole (:mod:`runtime.base.owned_dir`).
"""

from __future__ import annotations

import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from runtime.base.banner import banner
from runtime.base.errors import FormationError
from runtime.base.names import c_identifier
from runtime.base.owned_dir import owned_dir
from runtime.ccode.casadi_c import CASADI_VERSION, casadi_c_sources
from runtime.ccode.context import ModelNames
from runtime.export.build import make
from runtime.export.export import resolve_controller
from runtime.export.fmu.controller import controller_layout
from runtime.export.fmu.headers import (
    check_version,
    header_dir,
    library_suffix,
    platform_folder,
)
from runtime.export.fmu.plant import PLANT_STATUS, plant_function, plant_layout
from runtime.export.fmu.render import FmuSpec, check_identifier, fmu_files
from runtime.fsmc.model import scheme_of
from runtime.fsmc.render import controller_files
from runtime.model.reference import ModelRef
from runtime.scenario.spec import load_scenario
from runtime.team.step import load_team_models, paper_functions


@dataclass(frozen=True)
class FmuResult:
    """What :func:`export_fmu` wrote."""

    out_dir: Path
    fmu: Path
    model_identifier: str
    fmi: int
    kind: str
    scenario: str
    n_variables: int


def controller_spec(
    model: str | Path | ModelRef | None, scenario: str | Path | None, command: str
) -> FmuSpec:
    """The controller FMU of the model (any scheme and order) with the scenario's gains."""
    ref, _, fns, defaults = resolve_controller(model, scenario)
    sch = scheme_of(fns.relative_state)
    files = controller_files(fns, defaults, "double", command=command)
    ident = check_identifier(f"fsmc_{c_identifier(fns.model)}")
    scheme = f"{'l-l' if sch.ll else 'l-psi'} scheme, order {sch.order}"
    return FmuSpec(
        model_identifier=ident,
        model_name=f"fsmc {fns.model}",
        description=f"follower controller (SMC + adaptive fuzzy compensator, eq. 11-21) of "
        f"model {ref.label} ({scheme}), gains of scenario {defaults.scenario.name}",
        layout=controller_layout(defaults, sch),
        model_template="fmu/controller_model.c.jinja",
        model_context={},
        model_files=files,
        model_headers=["fsmc_controller.h"],
        step_size=defaults.period,
        stop_time=defaults.scenario.duration,
        source=f"model {fns.model!r} and {defaults.source}",
        scenario=defaults.scenario.name,
    )


def _sizes(fn: ca.Function) -> dict[str, int]:
    sx = fn if fn.is_a("SXFunction") else fn.expand()
    return {"arg": sx.sz_arg(), "res": sx.sz_res(), "iw": sx.sz_iw(), "w": sx.sz_w()}


def plant_spec(scenario: str | Path, command: str) -> FmuSpec:
    """The plant FMU of the scenario's team (eq. 3, RK4 inside ``doStep``)."""
    sc = load_scenario(scenario)
    if paper_functions(sc) is None:
        load_team_models(sc)  # a model of the wrong scheme is refused here, by name
    fn = plant_function(sc)
    ident = check_identifier(f"plant_{c_identifier(sc.name)}")
    names = ModelNames(ident)
    source = f"scenario {sc.name!r}"
    tool = f"casadi.CodeGenerator {CASADI_VERSION} and runtime/ccode/c_polish.py"
    casadi_name = "team_plant"
    renamed = ca.Function(
        names.casadi_function(casadi_name),
        (sx := fn if fn.is_a("SXFunction") else fn.expand()).sx_in(),
        sx.call(sx.sx_in()),
        sx.name_in(),
        sx.name_out(),
    )
    files = casadi_c_sources(
        {casadi_name: fn}, [casadi_name], names, real="double", banner=banner("c", source, tool)
    )
    header = next(n for n in files if n.endswith(".h"))
    return FmuSpec(
        model_identifier=ident,
        model_name=f"plant {sc.name}",
        description=f"the team of scenario {sc.name} ({len(sc.robot_ids)} robots) under eq. "
        f"(3), RK4 of dt = {sc.dt:g} s inside each step of T = {sc.controller_period:g} s",
        layout=plant_layout(sc),
        model_template="fmu/plant_model.c.jinja",
        model_context={
            "n_robots": len(sc.robot_ids),
            "n_followers": len(sc.followers),
            "first_robot": str(sc.robot_ids[0]),
            "first_follower": str(sc.followers[0].id),
            "period": repr(float(sc.controller_period)),
            "casadi_function": names.casadi_function(casadi_name),
            "sz": _sizes(renamed),
            "status": PLANT_STATUS,
        },
        model_files=files,
        model_headers=[header],
        step_size=sc.controller_period,
        stop_time=sc.duration,
        source=source,
        scenario=sc.name,
    )


def build_binary(sources: Path, headers: Path, out: Path) -> None:
    """Build ``out`` (the FMU's shared library) with ``sources/Makefile``."""
    make(sources, variables={"FMI_HEADERS": str(headers), "OUT": str(out)})


def write_fmu(folder: Path, path: Path) -> None:
    """Zip ``folder`` (an unpacked FMU) into ``path``, entries in sorted order."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(p for p in folder.rglob("*") if p.is_file()):
            zf.write(f, f.relative_to(folder).as_posix())


def export_fmu(
    out_dir: Path,
    *,
    fmi: int = 2,
    model: str | Path | ModelRef | None = None,
    scenario: str | Path | None = None,
    plant: str | Path | None = None,
    headers: Path | None = None,
    command: str = "formation export-fmu",
    force: bool = False,
) -> FmuResult:
    """Write the controller FMU (or, with ``plant``, the plant FMU of that scenario) for
    FMI ``fmi`` (2 or 3) into ``out_dir``, built against ``headers`` (default: fmpy's)."""
    check_version(fmi)
    folder = header_dir(fmi, headers)
    if plant is not None:
        if model is not None or scenario is not None:
            raise FormationError("--plant SCENARIO takes neither --model nor --scenario")
        spec, kind = plant_spec(plant, command), "plant"
    else:
        spec, kind = controller_spec(model, scenario, command), "controller"
    files = fmu_files(spec, fmi, folder, command)
    ident = spec.model_identifier
    with owned_dir(Path(out_dir), command=command, force=force) as tmp:
        with tempfile.TemporaryDirectory(prefix="formation-fmu-") as scratch:
            root = Path(scratch) / ident
            for name, text in files.items():
                path = root / name
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text, encoding="utf-8", newline="\n")
            binary = root / "binaries" / platform_folder(fmi) / f"{ident}{library_suffix()}"
            binary.parent.mkdir(parents=True)
            build_binary(root / "sources", folder, binary)
            write_fmu(root, tmp / f"{ident}.fmu")
    fmu = Path(out_dir) / f"{ident}.fmu"
    return FmuResult(
        Path(out_dir), fmu, ident, fmi, kind, spec.scenario, len(spec.layout.variables)
    )


__all__ = ["FmuResult", "export_fmu"]

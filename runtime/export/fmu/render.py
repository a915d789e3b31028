"""The FMU's files, rendered from ``templates/fmu/``.

One C file per FMU (``<modelIdentifier>.c``, ``templates/fmu/fmu.c.jinja``): the
variables' tables, the model's part (``controller_model.c.jinja``: ``fsmc_step``;
``plant_model.c.jinja``: the team's plant), the FMI 2.0 or 3.0 API
(``fmi2_api.c.jinja``, ``fmi3_api.c.jinja``) and stubs for the rest of the API, read
from the header's typedefs (:func:`runtime.export.fmu.headers.unsupported_functions`).
Beside it the model's own C (the controller's ``fsmc_controller.{h,c}`` and CasADi
C, or the plant's CasADi C), ``modelDescription.xml``, ``sources/Makefile`` and, for
FMI 3, ``sources/buildDescription.xml``.
"""

from __future__ import annotations

import hashlib
import math
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from runtime.base.banner import banner, template_label
from runtime.base.errors import FormationError
from runtime.base.names import c_identifier
from runtime.base.owned_dir import tool_version
from runtime.base.templating import render
from runtime.ccode.reals import strict_flags
from runtime.export.fmu.headers import unsupported_functions
from runtime.export.fmu.variables import KIND_CODES, Layout, Variable

#: The FMI functions ``templates/fmu/fmi<v>_api.c.jinja`` implement.
IMPLEMENTED = {
    2: {
        "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
        "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal",
        "fmi2GetInteger", "fmi2SetReal", "fmi2SetInteger", "fmi2GetFMUstate",
        "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize",
        "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate", "fmi2DoStep", "fmi2CancelStep",
        "fmi2GetRealStatus",
    },
    3: {
        "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange",
        "fmi3InstantiateCoSimulation", "fmi3InstantiateScheduledExecution",
        "fmi3FreeInstance", "fmi3EnterInitializationMode", "fmi3ExitInitializationMode",
        "fmi3EnterStepMode", "fmi3Terminate", "fmi3Reset", "fmi3GetFloat64", "fmi3GetInt32",
        "fmi3SetFloat64", "fmi3SetInt32", "fmi3GetFMUState", "fmi3SetFMUState",
        "fmi3FreeFMUState", "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState",
        "fmi3DeserializeFMUState", "fmi3DoStep",
    },
}  # fmt: skip


@dataclass(frozen=True)
class FmuSpec:
    """What distinguishes one FMU: its identifier (a C identifier, the binary's name),
    title, variables, the model part's template and context, the model's C files and
    headers, the default experiment, what its banners name as its source and the scenario
    its start values come from."""

    model_identifier: str
    model_name: str
    description: str
    layout: Layout
    model_template: str
    model_context: Mapping[str, object]
    model_files: Mapping[str, str]
    model_headers: Sequence[str]
    step_size: float
    stop_time: float
    source: str
    scenario: str


def check_identifier(name: str) -> str:
    """``name`` if it is a C identifier of at most 64 characters (an FMU's
    ``modelIdentifier`` names its binary and C symbols), else :class:`FormationError`."""
    if c_identifier(name) != name or len(name) > 64:
        raise FormationError(f"{name!r} cannot be an FMU model identifier (a C identifier)")
    return name


def _xml_number(value: float, integer: bool) -> str:
    if integer:
        return str(int(value))
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(float(value))


def _c_double(value: float) -> str:
    if math.isinf(value):
        return "HUGE_VAL" if value > 0 else "-HUGE_VAL"
    text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"


def _attrs(v: Variable) -> str:
    """The start value and range attributes of ``v``'s type element."""
    parts = []
    if v.start is not None:
        parts.append(f'start="{_xml_number(v.start, v.integer)}"')
    if v.kind in ("fixed", "tunable"):
        if math.isfinite(v.low):
            parts.append(f'min="{_xml_number(v.low, v.integer)}"')
        if math.isfinite(v.high):
            parts.append(f'max="{_xml_number(v.high, v.integer)}"')
    return "".join(" " + p for p in parts)


def _rows(items: Sequence[str], per: int = 4) -> list[str]:
    return [", ".join(items[i : i + per]) + "," for i in range(0, len(items), per)]


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def fmu_files(spec: FmuSpec, fmi: int, headers: Path, command: str) -> dict[str, str]:
    """``{path inside the FMU: text}``: ``modelDescription.xml`` and ``sources/``."""
    check_identifier(spec.model_identifier)
    lay = spec.layout
    variables = lay.variables
    c_name = f"{spec.model_identifier}.c"
    sources = [c_name, *(n for n in spec.model_files if n.endswith(".c"))]
    low = [v.low if v.kind in ("fixed", "tunable") else -math.inf for v in variables]
    high = [v.high if v.kind in ("fixed", "tunable") else math.inf for v in variables]
    context: dict[str, object] = {
        "fmi": fmi,
        "title": spec.description,
        "model_identifier": spec.model_identifier,
        "model_headers": list(spec.model_headers),
        "nr": lay.n_real,
        "ni": lay.n_int,
        "kinds": KIND_CODES,
        "offsets": lay.offsets,
        "names": _rows([_c_string(v.name) for v in variables]),
        "kind_rows": _rows([str(KIND_CODES[v.kind]) for v in variables], 16),
        "finite_rows": _rows([str(int(v.finite)) for v in variables], 16),
        "start_rows": _rows([_c_double(v.start or 0.0) for v in variables]),
        "low_rows": _rows([_c_double(x) for x in low]),
        "high_rows": _rows([_c_double(x) for x in high]),
        "error": f"fmi{fmi}Error",
        "stubs": unsupported_functions(fmi, headers, IMPLEMENTED[fmi]),
        "model_template": spec.model_template,
        **spec.model_context,
    }
    # the GUID: what the binary and the description are made of, hashed
    digest = hashlib.sha256(repr((fmi, context, sorted(spec.model_files.items()))).encode())
    h = digest.hexdigest()
    guid = f"{{{h[0:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}}}"
    context["guid"] = guid

    def banner_of(template: str, style: str) -> str:
        return banner(style, spec.source, template_label(template))

    files = {f"sources/{n}": t for n, t in spec.model_files.items()}
    files[f"sources/{c_name}"] = render(
        "fmu/fmu.c.jinja", banner=banner_of("fmu/fmu.c.jinja", "c"), **context
    )
    nofma = "-mno-fma" if platform.machine() in ("x86_64", "AMD64") else ""
    files["sources/Makefile"] = render(
        "fmu/Makefile.jinja",
        banner=banner_of("fmu/Makefile.jinja", "hash"),
        fmi=fmi,
        model_identifier=spec.model_identifier,
        source_files=sources,
        strict_flags=" ".join(strict_flags("double")[:5]),
        nofma=nofma,
    )
    description = {
        "fmi": fmi,
        "guid": guid,
        "model_name": spec.model_name,
        "description": spec.description,
        "tool": f"formation-smc {tool_version()} ({command})",
        "model_identifier": spec.model_identifier,
        "source_files": sources,
        "stop_time": repr(float(spec.stop_time)),
        "step_size": repr(float(spec.step_size)),
        "variables": [
            {
                "name": v.name,
                "vr": v.vr,
                "description": v.description,
                "causality": v.causality,
                "variability": v.variability,
                "kind": v.kind,
                "integer": v.integer,
                "attrs": _attrs(v),
            }
            for v in variables
        ],
        "outputs": lay.outputs(),
        "output_indices": [i + 1 for i, v in enumerate(variables) if v.kind == "output"],
    }
    files["modelDescription.xml"] = render(
        "fmu/modelDescription.xml.jinja",
        banner=banner_of("fmu/modelDescription.xml.jinja", "markdown").rstrip("\n"),
        **description,
    )
    if fmi == 3:
        files["sources/buildDescription.xml"] = render(
            "fmu/buildDescription.xml.jinja",
            banner=banner_of("fmu/buildDescription.xml.jinja", "markdown").rstrip("\n"),
            model_identifier=spec.model_identifier,
            source_files=sources,
        )
    return files

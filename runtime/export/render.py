"""The export's files, rendered from ``templates/fsmc/`` and ``templates/export_c/``.

:func:`export_context` adds to the controller's context
(:func:`runtime.fsmc.render.controller_context`) the golden vectors of the
self-test; :func:`export_files` renders every file of the export with the model's
CasADi C (eq. 4-7) and checks that a float export is float-only.
"""

from __future__ import annotations

import math

import numpy as np

from runtime.base.banner import banner, template_label
from runtime.base.errors import FormationError
from runtime.base.templating import render
from runtime.ccode.c_polish import c_real_literal, check_float_only, to_float32
from runtime.ccode.reals import FLOAT_ONLY_FILES
from runtime.export.deviations import WHY, deviations_markdown, rule_counts, rule_order
from runtime.export.golden import Golden, golden_vectors
from runtime.export.model_text import model_context
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import (
    ControllerModel,
    ExportNames,
    model_c_sources,
    model_c_sources_names,
)
from runtime.fsmc.render import FILES_TEMPLATES, controller_context
from runtime.model.facts import ModelFacts
from runtime.pil.cost import CLOCKS_MHZ, MEASURED_INSNS, MEASURED_STACK_STEP
from runtime.pil.firmware import MAX_FOLLOWERS
from runtime.pil.machines import DEFAULT as DEFAULT_MACHINE
from runtime.pil.machines import MACHINES

#: Steps of the golden sequence embedded in the self-test.
SELFTEST_STEPS = 250
#: Smallest magnitude written into data tables (below: 0, far under any tolerance).
_DATA_FLOOR = {"double": 1e-290, "float": 1e-30}


def _data_lit(value: float, real: str) -> str:
    """A data-table literal: exact round trip, magnitudes under the floor written as 0."""
    value = float(value)
    if abs(value) < _DATA_FLOOR[real]:
        value = 0.0
    if real == "float" and math.isinf(to_float32(value)):
        raise FormationError(f"the value {value!r} is out of the range of float")
    return c_real_literal(value, real)


def rows(table: np.ndarray, real: str, per_line: int = 4) -> list[str]:
    """A 2-D table as C initialiser lines ``{a, b, ...},`` (long rows wrapped)."""
    lines = []
    for row in np.atleast_2d(table):
        items = [_data_lit(v, real) for v in row]
        chunks = [", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)]
        lines.append("{" + ",\n   ".join(chunks) + "},")
    return lines


def _castor_expression(fns: ControllerModel, defaults: ControllerDefaults, real: str) -> str:
    """The C expression of the follower's castor offset (eq. 4) in the self-test: the
    configured radius for the paper's castor on the rim, else the model's own number."""
    offset = fns.castor_offset(defaults.radius)
    return "cfg.radius" if offset is None else c_real_literal(offset, real)


def export_context(
    fns: ControllerModel, defaults: ControllerDefaults, real: str, golden: Golden, command: str
) -> dict[str, object]:
    """Everything the fsmc templates print, decided here."""
    context = controller_context(fns, defaults, real, command)
    check = golden.check(real)
    context["selftest"] = {
        "n": golden.inputs.n_steps,
        "source": golden.inputs.description,
        "variant": golden.variant,
        "inputs": rows(
            np.column_stack([golden.inputs.leader, golden.inputs.follower, golden.inputs.desired]),
            real,
            per_line=6,
        ),
        "u": rows(np.where(np.isfinite(golden.u), golden.u, 0.0), real),
        "check": [
            ", ".join("1" if c else "0" for c in check[i : i + 25]) + ","
            for i in range(0, len(check), 25)
        ],
        "n_checked": int(np.sum(check)),
        "castor": _castor_expression(fns, defaults, real),
        "theta": rows(golden.theta, real),
    }
    return context


def m4_context() -> dict[str, object]:
    """The measured cost of ``fsmc_step`` on the Cortex-M4 (:mod:`runtime.pil.cost`)."""
    rows = []
    for variant, insns in MEASURED_INSNS.items():
        row: dict[str, object] = {"variant": variant, "insns": f"{insns:,}"}
        for mhz in CLOCKS_MHZ:
            us = insns / mhz
            row[f"us_{mhz}"] = f"{us:.0f}"
            row[f"share_{mhz}"] = f"{us / 10:.1f} %"
        row["stack"] = MEASURED_STACK_STEP[variant]
        rows.append(row)
    return {"rows": rows, "clocks": CLOCKS_MHZ, "firmware_ram": MAX_FOLLOWERS}


def cross_context(target: str | None) -> dict[str, object]:
    """The core the export's Makefile comment, CMake toolchain file and README
    cross-compile for: the board of ``--target`` (:mod:`runtime.pil.machines`), else a
    Cortex-M4F."""
    m = MACHINES[target or DEFAULT_MACHINE]
    core = m.core if target else "Cortex-M4F"
    return {
        "core": core,
        "fpu": m.fpu,
        "double_fpu": bool(target) and m.double_fpu,
        "no_fpu": not m.has_fpu,
        "cflags": f"-Os {m.cflags} -ffunction-sections -fdata-sections",
        "build": f"build-{m.name}" if target else "build-m4",
    }


def deviation_summary() -> list[dict[str, object]]:
    """Per tool and rule: the findings of the deviation record and why they are safe."""
    counts = rule_counts()
    return [
        {"tool": tool, "rule": rule, "n": n, "why": WHY[rule]}
        for (tool, rule), n in sorted(counts.items(), key=lambda kv: rule_order(*kv[0]))
    ]


def export_files(
    fns: ControllerModel,
    defaults: ControllerDefaults,
    real: str,
    *,
    command: str = "formation export-c",
    target: str | None = None,
    facts: ModelFacts | None = None,
) -> dict[str, str]:
    """``{file name: text}`` of the whole export (deterministic); ``target`` adds the
    processor-in-the-loop firmware's part to the README (its files are
    :func:`runtime.pil.firmware.firmware_files`); ``facts``, the model's assumptions
    (:mod:`runtime.export.model_text`), go into the README and the header."""
    golden = golden_vectors(defaults, fns, SELFTEST_STEPS)
    if np.any(golden.codes != 0):
        raise FormationError("the self-test's golden run hit an error code")
    source = f"model {fns.model!r} and {defaults.source}"
    files = model_c_sources(fns, real, source)
    context = export_context(fns, defaults, real, golden, command)
    context["target"] = target
    context["model_facts"] = (
        model_context(facts, ExportNames(fns.model).casadi_base + ".c") if facts else None
    )
    context["cross"] = cross_context(target)
    context["m4"] = m4_context()
    context["deviations"] = deviation_summary()
    for name, (template, style) in FILES_TEMPLATES.items():
        text = render(template, banner=banner(style, source, template_label(template)), **context)
        files[name] = text
    files["DEVIATIONS.md"] = banner(
        "markdown", source, "runtime/export/deviations.py"
    ) + deviations_markdown(ExportNames(fns.model).casadi_base)
    if real == "float":  # the target's code; the host tools print through double
        for name in (*model_c_sources_names(fns), *FLOAT_ONLY_FILES):
            check_float_only(files[name], name)
    return files

"""``formation export-py``: the follower controller as one Python module needing only NumPy.

The module (``templates/export_py/fsmc_numpy.py.jinja``) holds the model's generated functions
(``relative_state`` eq. 4-6, ``G_inv`` eq. 7, the nominal ``d_0`` of eq. 8) and the
controller step of the Python backend (:func:`runtime.control.law.follower_step_function`:
eq. 13, 16, 19-21, or the first-order law of docs/kinematic.md), each printed from its
CasADi graph by :mod:`runtime.export.py_printer`, and a ``Controller`` class running the
checks of ``fsmc_step`` (:data:`~runtime.fsmc.codes.STEP_CHECKS`) in their order. The
scenario's gains, memberships, period and radius are baked in, as in ``export-c``.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import casadi as ca

from runtime.base.banner import banner, comment_text, template_label
from runtime.base.names import c_identifier
from runtime.base.owned_dir import owned_dir
from runtime.base.templating import render
from runtime.ccode.casadi_c import CASADI_VERSION
from runtime.control.law import follower_step_function
from runtime.control.ll_scheme import SIN_GAMMA_MIN
from runtime.export.py_printer import CONVERSIONS, HELPERS, python_function
from runtime.fsmc.codes import CODE, STEP_CHECKS
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import scheme_of
from runtime.model.functions import SchemeFunctions
from runtime.model.reference import ModelRef

TEMPLATE = "export_py/fsmc_numpy.py.jinja"


@dataclass(frozen=True)
class PyExportResult:
    """What :func:`export_py` wrote."""

    out_dir: Path
    model: str
    scenario: str
    module: str
    files: tuple[str, ...]


def module_name(model: str) -> str:
    """The module's name for ``model``: ``fsmc_<model>`` made an identifier."""
    return f"fsmc_{c_identifier(model)}".lower()


def _visible(text: str) -> str:
    """``text`` safe in the module's docstring: printable, no quote or backslash."""
    return comment_text(text, "hash").replace("\\", "/").replace('"', "'")


def numpy_module_source(
    funcs: SchemeFunctions, defaults: ControllerDefaults, *, source: str, command: str
) -> str:
    """The text of the controller module of ``funcs`` with the gains of ``defaults``."""
    cfg, fz = defaults.controller, defaults.fuzzy
    sch = scheme_of(funcs.relative_state)
    step = follower_step_function(funcs, defaults.period, cfg, fz)
    from runtime.control.law import nominal_d_of as scheme_nominal_d_function

    fns: list[tuple[ca.Function, str, str]] = [
        (funcs.relative_state, "relative_state", "The relative state (eq. 4-6)."),
        (funcs.G_inv, "G_inv", "G^-1 (eq. 7): a 2 x 2 array."),
        (
            scheme_nominal_d_function(funcs),
            "nominal_d",
            "The nominal d_0 = L u_i + F (eq. 8 at Delta = 0, pi = 0).",
        ),
        (
            step,
            "controller_step",
            "One controller step (eq. 13-21): u, s, d_hat, Theta_next, x.",
        ),
    ]
    rel_args = ", ".join(f'slots["{n}"]' for n in funcs.relative_state.name_in())
    code = {c.name: CODE[c.code].value for c in STEP_CHECKS}
    tool = (
        f"runtime/export/py_printer.py over CasADi {CASADI_VERSION} and {template_label(TEMPLATE)}"
    )
    return render(
        TEMPLATE,
        banner=banner("hash", source, f"{comment_text(command, 'hash')}: {tool}"),
        model_text=_visible(funcs.name),
        scenario_text=_visible(defaults.scenario.name),
        model_repr=repr(funcs.name),
        scenario_repr=repr(defaults.scenario.name),
        scheme=funcs.scheme,
        scheme_repr=repr(funcs.scheme),
        order=sch.order,
        ll=sch.ll,
        variant=cfg.variant,
        variant_repr=repr(cfg.variant),
        adaptation=cfg.adaptation,
        n_refs=sch.n_refs,
        state_size=sch.state_size,
        n_rules=fz.n_rules,
        radius_repr=repr(float(defaults.radius)),
        period_repr=repr(float(defaults.period)),
        gamma=[repr(float(g)) for g in cfg.gamma],
        compensated=cfg.compensated,
        sin_gamma_min=repr(SIN_GAMMA_MIN),
        half_max=repr(sys.float_info.max / 2),
        codes=[(c.value, repr(c.name)) for c in CODE.values()],
        code=code,
        rel_args=rel_args,
        helpers=HELPERS.rstrip("\n"),
        conversions=CONVERSIONS.rstrip("\n"),
        functions=[python_function(f, name, doc).rstrip("\n") for f, name, doc in fns],
    )


def export_py(
    out_dir: Path,
    *,
    model: str | Path | ModelRef | None = None,
    scenario: str | Path | None = None,
    command: str = "formation export-py",
    force: bool = False,
) -> PyExportResult:
    """Write the controller module (and a README) into ``out_dir``, an owned folder
    replaced as a whole (:mod:`runtime.base.owned_dir`). ``model`` and ``scenario`` as
    :func:`runtime.export.export.resolve_controller` takes them."""
    from runtime.export.export import resolve_controller

    ref, funcs, _, defaults = resolve_controller(model, scenario)
    name = module_name(funcs.name)
    text = numpy_module_source(funcs, defaults, source=f"model {ref.label}", command=command)
    readme = render(
        "export_py/README.md.jinja",
        module=name,
        model=funcs.name,
        scenario=defaults.scenario.name,
        scheme=funcs.scheme,
        order=scheme_of(funcs.relative_state).order,
        command=command,
        banner=banner(
            "markdown", f"model {ref.label}", template_label("export_py/README.md.jinja")
        ),
    )
    files = {f"{name}.py": text, "README.md": readme}
    with owned_dir(Path(out_dir), command=command, force=force) as tmp:
        for fname, body in files.items():
            with open(tmp / fname, "w", encoding="utf-8", newline="\n") as handle:
                handle.write(body)
        load_module(tmp / f"{name}.py")  # it imports: syntax and names hold
    return PyExportResult(Path(out_dir), ref.label, defaults.scenario.name, name, tuple(files))


def load_module(path: Path) -> ModuleType:
    """Import the exported module at ``path`` (under a private name, not in sys.modules)."""
    spec = importlib.util.spec_from_file_location(f"_formation_export_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod

"""Write a model's generated folder: CasADi files, C library, self-test, API.md, manifest.

Layout of ``out_dir``::

    casadi/<function>.casadi       Function.save of each function
    c/formation_<m>_casadi.c/.h    CasADi's C of all functions (polished)
    c/formation_<m>.h/.c           plain fixed-size-array API (wrappers)
    c/selftest.c                   self-test main at the stored test vectors
    c/Makefile, c/CMakeLists.txt   static library lib formation_<m>
    API.md                         documentation of every function
    manifest.json                  source hash, tool versions, functions, file hashes

Everything is written into a private folder next to ``out_dir`` and swapped
in only when complete (:mod:`runtime.base.owned_dir`): a failure leaves an
existing ``out_dir`` untouched, and a folder holding files the manifest does not
list is refused unless ``force``. All text is written with ``\\n`` line ends.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import casadi as ca

from derive.codegen.functions import SpecError, validate_specs
from derive.codegen.manifest import MANIFEST_NAME, file_hashes, generate_command, manifest_text
from derive.function_spec import FunctionSpec
from runtime.base.banner import banner, banner_lines, template_label
from runtime.base.owned_dir import owned_dir
from runtime.base.templating import render
from runtime.ccode.casadi_c import CASADI_VERSION, casadi_c_sources
from runtime.ccode.context import ModelNames, function_context, model_context
from runtime.ccode.reals import REALS
from runtime.ccode.selftest_data import PointsByFunction, evaluate_points

__all__ = ["write_artifacts"]

# file in c/ (MODEL stands for the model prefix) -> (template, comment style of its banner)
_C_TEMPLATES = {
    "MODEL.h": ("derive/formation_MODEL.h.jinja", "c"),
    "MODEL.c": ("derive/formation_MODEL.c.jinja", "c"),
    "selftest.c": ("derive/selftest.c.jinja", "c"),
    "Makefile": ("derive/Makefile.jinja", "hash"),
    "CMakeLists.txt": ("derive/CMakeLists.txt.jinja", "hash"),
}


def _check_functions(specs: Sequence[FunctionSpec], functions: Mapping[str, ca.Function]) -> None:
    """The CasADi Functions must be the ones the specs describe (names and sizes)."""
    if set(functions) != {s.name for s in specs}:
        raise SpecError(
            f"functions {sorted(functions)} do not match specs {sorted(s.name for s in specs)}"
        )
    for spec in specs:
        f = functions[spec.name]
        want_in = [(a.name, (a.size, 1)) for a in spec.inputs]
        want_out = [(o.name, o.shape) for o in spec.outputs]
        got_in = [(f.name_in(i), f.size_in(i)) for i in range(f.n_in())]
        got_out = [(f.name_out(i), f.size_out(i)) for i in range(f.n_out())]
        if got_in != want_in or got_out != want_out:
            raise SpecError(f"function {spec.name!r}: CasADi signature differs from its spec")


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="\n") as handle:
        handle.write(text)


def _check_extra_files(extra_files: Mapping[str, str]) -> None:
    reserved = {"API.md", MANIFEST_NAME}
    for name in extra_files:
        path = Path(name)
        if path.is_absolute() or ".." in path.parts or not path.parts:
            raise SpecError(f"extra file {name!r} must be a relative path inside the folder")
        if name in reserved or path.parts[0] in ("c", "casadi"):
            raise SpecError(f"extra file {name!r} would replace a generated file")


def write_artifacts(
    specs: Sequence[FunctionSpec],
    functions: Mapping[str, ca.Function],
    out_dir: Path,
    *,
    model_name: str,
    model_source_text: str,
    test_points: PointsByFunction,
    real: str = "double",
    model_source: str | None = None,
    extra_files: Mapping[str, str] | None = None,
    command: str | None = None,
    force: bool = False,
    staged: bool = False,
) -> Path:
    """Generate the folder ``out_dir`` for one model and return its path.

    ``functions`` come from :func:`~derive.codegen.functions.build_functions`
    of the same ``specs``; ``test_points[name]`` lists input dicts at which
    the self-test checks function ``name`` (expected values are computed here
    with CasADi). ``real`` is the C type, ``"double"`` or ``"float"``.
    ``model_source`` names the model file in the banners (default: the model name).
    ``extra_files`` (relative path -> text, e.g. ``{"REPORT.md": ...}``) are
    written into the same folder, in the same swap, and hashed in the manifest;
    their banners are the caller's. ``command`` is recorded in the manifest
    (default ``formation generate --model <model_name>``, with ``--real float``);
    ``force`` replaces a folder that holds files the tool did not write. With ``staged``
    ``out_dir`` is the caller's private folder of :func:`~runtime.base.owned_dir.owned_dir`,
    which swaps it in, and the files are written into it directly.
    """
    if real not in REALS:
        raise SpecError(f"real type must be one of {', '.join(REALS)}, not {real!r}")
    validate_specs(specs)
    _check_functions(specs, functions)
    extra_files = dict(extra_files or {})
    _check_extra_files(extra_files)
    source = f"model {model_name!r}" + (f" ({model_source})" if model_source else "")
    names = ModelNames(model_name)
    points = evaluate_points(specs, functions, test_points, real)
    contexts = [function_context(s, functions[s.name], names, points[s.name], real) for s in specs]
    context = model_context(names, contexts, real, source)

    if command is None:
        command = generate_command(model_name, real)
    fill = partial(
        _fill, specs=specs, functions=functions, source=source, names=names, context=context,
        extra_files=extra_files, model_name=model_name, model_source_text=model_source_text,
        real=real, command=command,
    )  # fmt: skip
    if staged:
        fill(Path(out_dir))
        return Path(out_dir)
    with owned_dir(
        Path(out_dir),
        command=command,
        force=force,
        manifest_name=MANIFEST_NAME,
        generated_ok=True,
    ) as tmp:
        fill(tmp)
    return Path(out_dir)


def _fill(
    tmp: Path,
    *,
    specs: Sequence[FunctionSpec],
    functions: Mapping[str, ca.Function],
    source: str,
    names: ModelNames,
    context: dict[str, Any],
    extra_files: dict[str, str],
    model_name: str,
    model_source_text: str,
    real: str,
    command: str,
) -> None:
    """Write every file of the generated folder into ``tmp``, the manifest last."""
    _write_casadi_files(tmp, specs, functions)
    casadi_banner = banner(
        "c", source, f"casadi.CodeGenerator {CASADI_VERSION} and runtime/ccode/c_polish.py"
    )
    order = [s.name for s in specs]
    c_sources = casadi_c_sources(functions, order, names, real=real, banner=casadi_banner)
    for name, text in c_sources.items():
        _write(tmp / "c" / name, text)
    for pattern, (template, style) in _C_TEMPLATES.items():
        text = render(template, banner=banner(style, source, template_label(template)), **context)
        _write(tmp / "c" / pattern.replace("MODEL", names.prefix), text)
    api_banner = banner("markdown", source, template_label("derive/API.md.jinja"))
    _write(tmp / "API.md", render("derive/API.md.jinja", banner=api_banner, **context))
    for name, text in sorted(extra_files.items()):
        _write(tmp / name, text)
    manifest = manifest_text(
        notice=" ".join(banner_lines(source, "derive/codegen/manifest.py")),
        model_name=model_name,
        model_source_text=model_source_text,
        real=real,
        specs=specs,
        c_functions={s.name: names.wrapper(s.name) for s in specs},
        files=file_hashes(tmp),
        command=command,
    )
    _write(tmp / MANIFEST_NAME, manifest)


def _write_casadi_files(
    folder: Path, specs: Sequence[FunctionSpec], functions: Mapping[str, ca.Function]
) -> None:
    """``casadi/<name>.casadi`` of every function (CasADi's serialization, no banner possible)."""
    (folder / "casadi").mkdir()
    for spec in specs:
        functions[spec.name].save(str(folder / "casadi" / f"{spec.name}.casadi"))

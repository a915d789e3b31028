"""Everything the templates print, decided in Python: names, prototypes, sizes, docs.

A :class:`ModelNames` fixes the C names of one model (``l-l`` gives the
prefix ``formation_l_l``); :func:`function_context` describes one generated
function (its wrapper prototype, size macros, comment lines, API tables and
self-test tables) as plain strings and lists, so the templates only lay them
out. Matrices are flattened column-major, as CasADi stores them.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca

from runtime.base.names import SpecError, c_identifier
from runtime.ccode.c_polish import c_real_literal
from runtime.ccode.reals import model_flags
from runtime.ccode.selftest_data import TOLERANCES, SelftestPoint
from runtime.ccode.signature import FunctionSignature

__all__ = ["ModelNames", "function_context", "model_context"]

_WIDTH = 76


@dataclass(frozen=True)
class ModelNames:
    """The file and symbol names of one model's generated C."""

    model: str

    @property
    def prefix(self) -> str:
        """``formation_<model>``: prefix of every public C symbol and file."""
        return f"formation_{c_identifier(self.model)}"

    @property
    def macro(self) -> str:
        return self.prefix.upper()

    @property
    def casadi_base(self) -> str:
        """Base name of CasADi's C file and header (also its internal symbol prefix)."""
        return f"{self.prefix}_casadi"

    def casadi_function(self, name: str) -> str:
        """The C name of CasADi's entry point of function ``name``."""
        return f"{self.casadi_base}_{name}"

    def wrapper(self, name: str) -> str:
        """The C name of the plain fixed-size-array wrapper of function ``name``."""
        return f"{self.prefix}_{name}"


def _comment_safe(text: str) -> str:
    """``text`` on one line, unable to end a C comment."""
    return " ".join(text.split()).replace("*/", "* /")


def _wrap(text: str, indent: str = "") -> list[str]:
    return textwrap.wrap(
        _comment_safe(text), _WIDTH, initial_indent=indent, subsequent_indent=indent
    ) or [indent.rstrip()]


def _md_cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _symbols_text(symbols: Sequence[object]) -> str:
    return "[" + ", ".join(str(s) for s in symbols) + "]"


def _literal_rows(rows: Sequence[Sequence[float]], real: str) -> list[str]:
    return [", ".join(c_real_literal(v, real) for v in row) for row in rows]


def _size(shape: tuple[int, int]) -> int:
    return shape[0] * shape[1]


def _comment_lines(spec: FunctionSignature) -> list[str]:
    """The lines of the C doc comment of one wrapper (without the `` *`` prefix)."""
    lines = [f" {line}" for line in _wrap(f"{spec.name}: {spec.doc}")]
    lines += ["", " inputs:"]
    for a in spec.inputs:
        text = f"{a.name}[{a.size}] = {_symbols_text(a.symbols)}: {a.doc}"
        lines += [f" {line}" for line in _wrap(text, "  ")]
    lines += [" outputs (column-major: element (r, c) at [r + rows*c]):"]
    for o in spec.outputs:
        text = f"{o.name}[{_size(o.shape)}] ({o.shape[0]}x{o.shape[1]}): {o.doc}"
        lines += [f" {line}" for line in _wrap(text, "  ")]
    lines += ["", " Returns 0 on success, nonzero if CasADi's code reports an error."]
    return [line.rstrip() for line in lines]


def _size_macros(spec: FunctionSignature, macro: str) -> list[tuple[str, int]]:
    """``(name, value)`` of the size macros of one function's inputs and outputs."""
    macros = [(f"{macro}_{a.name.upper()}_SIZE", a.size) for a in spec.inputs]
    for o in spec.outputs:
        base = f"{macro}_{o.name.upper()}"
        macros += [
            (f"{base}_ROWS", o.shape[0]),
            (f"{base}_COLS", o.shape[1]),
            (f"{base}_SIZE", _size(o.shape)),
        ]
    return macros


def _selftest_tables(
    spec: FunctionSignature, points: Sequence[SelftestPoint], real: str
) -> dict[str, Any]:
    """The self-test's input and expected-output tables of one function, as C literals."""
    return {
        "n_points": len(points),
        "input_tables": [
            {
                "name": a.name,
                "size": a.size,
                "rows": _literal_rows([p.inputs[a.name] for p in points], real),
            }
            for a in spec.inputs
        ],
        "output_tables": [
            {
                "name": o.name,
                "size": _size(o.shape),
                "rows": _literal_rows([p.outputs[o.name] for p in points], real),
            }
            for o in spec.outputs
        ],
        "selftest_call_args": ", ".join(
            [f"in_{a.name}[p]" for a in spec.inputs] + [f"got_{o.name}" for o in spec.outputs]
        ),
    }


def _api_rows(spec: FunctionSignature) -> dict[str, Any]:
    """The Markdown table rows (escaped cells) of one function in API.md."""
    return {
        "doc_md": _md_cell(spec.doc),
        "md_inputs": [
            [f"`{a.name}`", str(a.size), f"`{_md_cell(_symbols_text(a.symbols))}`", _md_cell(a.doc)]
            for a in spec.inputs
        ],
        "md_outputs": [
            [f"`{o.name}`", f"{o.shape[0]}x{o.shape[1]}", str(_size(o.shape)), _md_cell(o.doc)]
            for o in spec.outputs
        ],
        "casadi_file": f"casadi/{spec.name}.casadi",
        "casadi_signature": f"{spec.name}({', '.join(a.name for a in spec.inputs)})"
        f" -> ({', '.join(o.name for o in spec.outputs)})",
    }


def function_context(
    spec: FunctionSignature,
    function: ca.Function,
    names: ModelNames,
    points: Sequence[SelftestPoint],
    real: str,
) -> dict[str, Any]:
    """The template variables of one function (all strings, ints and lists)."""
    params = [f"const formation_real {a.name}[{a.size}]" for a in spec.inputs]
    params += [f"formation_real {o.name}[{_size(o.shape)}]" for o in spec.outputs]
    wrapper = names.wrapper(spec.name)
    casadi_name = names.casadi_function(spec.name)
    return {
        "name": spec.name,
        "wrapper": wrapper,
        "prototype": f"int {wrapper}({', '.join(params)})",
        "comment": _comment_lines(spec),
        "size_macros": _size_macros(spec, f"{names.macro}_{spec.name.upper()}"),
        "casadi_name": casadi_name,
        "sz": {k: f"{casadi_name}_SZ_{k.upper()}" for k in ("arg", "res", "iw", "w")},
        "sz_values": {
            "arg": int(function.sz_arg()),
            "res": int(function.sz_res()),
            "iw": int(function.sz_iw()),
            "w": int(function.sz_w()),
        },
        "inputs": [{"index": i, "name": a.name, "size": a.size} for i, a in enumerate(spec.inputs)],
        "outputs": [
            {"index": i, "name": o.name, "size": _size(o.shape)} for i, o in enumerate(spec.outputs)
        ],
        **_selftest_tables(spec, points, real),
        **_api_rows(spec),
    }


def _check_macros(functions: Sequence[dict[str, Any]]) -> None:
    seen: dict[str, str] = {}
    for f in functions:
        for macro, _ in f["size_macros"]:
            if macro in seen:
                raise SpecError(f"C macro {macro} is defined twice ({seen[macro]} and {f['name']})")
            seen[macro] = f["name"]


def model_context(
    names: ModelNames, functions: Sequence[dict[str, Any]], real: str, source: str
) -> dict[str, Any]:
    """The template variables shared by all files of one model."""
    _check_macros(functions)
    rtol, atol = TOLERANCES[real]
    return {
        "model": names.model,
        "source": source,
        "prefix": names.prefix,
        "macro": names.macro,
        "casadi_base": names.casadi_base,
        "header": f"{names.prefix}.h",
        "wrapper_source": f"{names.prefix}.c",
        "casadi_header": f"{names.casadi_base}.h",
        "casadi_source": f"{names.casadi_base}.c",
        "library": names.prefix,
        "real": real,
        "real_is_float": 1 if real == "float" else 0,
        "other_real": "double" if real == "float" else "float",
        "fabs": "fabsf" if real == "float" else "fabs",
        "rtol": c_real_literal(rtol, real),
        "atol": c_real_literal(atol, real),
        "rtol_text": f"{rtol:g}",
        "atol_text": f"{atol:g}",
        "model_flags": " ".join(model_flags(real)),
        # CMake sets the standard itself; -Werror is left to the parent project.
        "cmake_model_flags": " ".join(
            f for f in model_flags(real) if not f.startswith("-std=") and f != "-Werror"
        ),
        "functions": list(functions),
        "n_points": sum(f["n_points"] for f in functions),
    }

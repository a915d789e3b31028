"""FunctionSpecs to named CasADi Functions (with common-subexpression elimination).

Each :class:`~derive.function_spec.FunctionSpec` becomes one
``casadi.Function(spec.name, inputs, outputs, input_names, output_names)``:
one dense column ``SX.sym(arg.name, arg.size)`` per input, one dense SX matrix
per output, all outputs of a function converted with one memo and then put
through ``casadi.cse`` together, so subexpressions shared between outputs are
evaluated once. Specs are validated first (names usable as C identifiers,
no duplicates, no undeclared free symbols), because the same names become
C parameters, CasADi I/O names and file names.
"""

from __future__ import annotations

import keyword
import math
import re
from collections.abc import Iterable, Sequence

import casadi as ca
import sympy as sp

from derive.function_spec import FunctionSpec
from derive.sympy_to_casadi import Converter
from runtime.base.names import SpecError, c_identifier

__all__ = ["SpecError", "build_functions", "c_identifier", "validate_specs"]

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")

# C keywords and the names the C wrapper uses for its own locals.
_RESERVED = frozenset(
    """auto break case char const continue default do double else enum extern float for
    goto if inline int long register restrict return short signed sizeof static struct
    switch typedef union unsigned void volatile while _Bool _Complex _Imaginary
    arg res iw w mem main""".split()
)


def _check_name(name: str, what: str) -> None:
    if not isinstance(name, str) or not _IDENTIFIER.match(name):
        raise SpecError(f"{what} name {name!r} is not a C identifier ([A-Za-z][A-Za-z0-9_]*)")
    if name in _RESERVED or keyword.iskeyword(name):
        raise SpecError(f"{what} name {name!r} is reserved (C keyword or wrapper local)")


def _unique(names: Iterable[str], what: str) -> None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise SpecError(f"duplicate {what} {name!r}")
        seen.add(name)


def validate_specs(specs: Sequence[FunctionSpec]) -> None:
    """Raise :class:`SpecError` on any spec the generator cannot turn into C."""
    if not specs:
        raise SpecError("no functions to generate")
    _unique((s.name for s in specs), "function name")
    for spec in specs:
        _check_name(spec.name, "function")
        where = f"function {spec.name!r}"
        if not spec.inputs or not spec.outputs:
            raise SpecError(f"{where}: needs at least one input and one output")
        for arg in spec.inputs:
            _check_name(arg.name, f"{where}: input")
            if arg.size == 0:
                raise SpecError(f"{where}: input {arg.name!r} has no symbols")
            bad = [s for s in arg.symbols if not isinstance(s, sp.Symbol)]
            if bad:
                raise SpecError(f"{where}: input {arg.name!r} holds non-symbols {bad}")
        for out in spec.outputs:
            _check_name(out.name, f"{where}: output")
            if not isinstance(out.expr, sp.MatrixBase) or 0 in out.shape:
                raise SpecError(f"{where}: output {out.name!r} must be a non-empty SymPy Matrix")
        _unique([a.name for a in spec.inputs], f"{where}: input name")
        _unique([o.name for o in spec.outputs], f"{where}: output name")
        shared = sorted({a.name for a in spec.inputs} & {o.name for o in spec.outputs})
        if shared:
            raise SpecError(
                f"{where}: {', '.join(map(repr, shared))} names both an input and an output"
                " (CasADi rejects duplicate I/O names and C parameters must differ)"
            )
        _unique((str(s) for a in spec.inputs for s in a.symbols), f"{where}: input symbol")
        try:
            spec.free_symbol_check()
        except ValueError as exc:
            raise SpecError(str(exc)) from exc


def _build_one(spec: FunctionSpec) -> ca.Function:
    sx_in = [ca.SX.sym(arg.name, arg.size) for arg in spec.inputs]
    symbol_map = {
        s: sx[i]
        for arg, sx in zip(spec.inputs, sx_in, strict=True)
        for i, s in enumerate(arg.symbols)
    }
    converter = Converter(symbol_map)
    sx_out = [
        converter.matrix(out.expr, f"function {spec.name}, output {out.name}")
        for out in spec.outputs
    ]
    sx_out = [ca.densify(e) for e in ca.cse(sx_out)]
    # atan2 returns -pi for a vanishing negative sine (rounding of an angle at pi):
    # angles are documented in (-pi, pi], so -pi is mapped to pi, explicitly.
    sx_out = [
        ca.if_else(e <= -math.pi, e + 2.0 * math.pi, e) if out.angle else e
        for e, out in zip(sx_out, spec.outputs, strict=True)
    ]
    return ca.Function(
        spec.name,
        sx_in,
        sx_out,
        [a.name for a in spec.inputs],
        [o.name for o in spec.outputs],
    )


def build_functions(specs: Sequence[FunctionSpec]) -> dict[str, ca.Function]:
    """One named CasADi Function per spec, keyed by ``spec.name`` (in spec order).

    Inputs are dense columns named after the :class:`Arg` names, outputs dense
    matrices named after the :class:`Output` names. Raises :class:`SpecError`
    for an invalid spec and ``ConversionError`` for an unsupported SymPy node.
    """
    validate_specs(specs)
    return {spec.name: _build_one(spec) for spec in specs}

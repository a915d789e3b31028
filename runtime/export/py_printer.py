"""A printer of CasADi's SX graph as plain Python: one function of straight-line code.

:func:`python_function` walks a Function's instructions (``n_instructions``,
``instruction_id``, ``instruction_input``, ``instruction_output``,
``instruction_constant``; an MX Function is expanded to SX first) and prints each as one
assignment to a work variable, in CasADi's own order: the generated code performs the
very floating-point operations CasADi's virtual machine does, in the same order, on
Python floats (IEEE double). Where Python would raise and C gives an IEEE value
(division by zero, ``sqrt`` of a negative number, ``exp`` overflow, ``sin`` of an
infinity), the printed code calls the helpers of :data:`HELPERS`, which return what the
C library does. Inputs are NumPy arrays (or numbers) read column-major, as CasADi stores
them; outputs are floats (1 x 1) or NumPy arrays of the output's shape.
"""

from __future__ import annotations

import keyword
import math
import re

import casadi as ca

from runtime.base.errors import FormationError

#: Operation code -> CasADi's name (``OP_ADD`` ...), for the error on an unsupported one.
_OP_NAMES = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}

#: Binary operations printed inline: code -> format of ``a``, ``b``.
_BINARY = {
    ca.OP_ADD: "{a} + {b}",
    ca.OP_SUB: "{a} - {b}",
    ca.OP_MUL: "{a} * {b}",
    ca.OP_DIV: "_div({a}, {b})",
    ca.OP_POW: "_pow({a}, {b})",
    ca.OP_CONSTPOW: "_pow({a}, {b})",
    ca.OP_ATAN2: "math.atan2({a}, {b})",
    ca.OP_FMIN: "_fmin({a}, {b})",
    ca.OP_FMAX: "_fmax({a}, {b})",
    ca.OP_FMOD: "_fmod({a}, {b})",
    ca.OP_COPYSIGN: "math.copysign({a}, {b})",
    ca.OP_HYPOT: "math.hypot({a}, {b})",
    ca.OP_LT: "float({a} < {b})",
    ca.OP_LE: "float({a} <= {b})",
    ca.OP_EQ: "float({a} == {b})",
    ca.OP_NE: "float({a} != {b})",
    ca.OP_AND: "float(bool({a}) and bool({b}))",
    ca.OP_OR: "float(bool({a}) or bool({b}))",
    ca.OP_IF_ELSE_ZERO: "({b} if {a} else 0.0)",
}
#: Unary operations: code -> format of ``a``.
_UNARY = {
    ca.OP_ASSIGN: "{a}",
    ca.OP_NEG: "-{a}",
    ca.OP_SQ: "{a} * {a}",
    ca.OP_TWICE: "{a} + {a}",
    ca.OP_INV: "_div(1.0, {a})",
    ca.OP_FABS: "abs({a})",
    ca.OP_SQRT: "_sqrt({a})",
    ca.OP_EXP: "_exp({a})",
    ca.OP_LOG: "_log({a})",
    ca.OP_SIN: "_sin({a})",
    ca.OP_COS: "_cos({a})",
    ca.OP_TAN: "_tan({a})",
    ca.OP_ASIN: "_asin({a})",
    ca.OP_ACOS: "_acos({a})",
    ca.OP_ATAN: "math.atan({a})",
    ca.OP_TANH: "math.tanh({a})",
    ca.OP_FLOOR: "_floor({a})",
    ca.OP_CEIL: "_ceil({a})",
    ca.OP_SIGN: "_sign({a})",
    ca.OP_NOT: "float(not {a})",
}

#: The helpers the printed code calls: C's results where Python would raise.
HELPERS = '''\
def _div(a, b):
    """a / b in IEEE double (a zero divisor gives +-inf or nan, as C does)."""
    try:
        return a / b
    except ZeroDivisionError:
        if a != a or a == 0.0:
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)


def _ieee(fun, x, overflow):
    try:
        return fun(x)
    except OverflowError:
        return overflow
    except ValueError:
        return math.nan


def _sqrt(x):
    return _ieee(math.sqrt, x, math.inf)


def _exp(x):
    return _ieee(math.exp, x, math.inf)


def _log(x):
    if x == 0.0:
        return -math.inf
    return _ieee(math.log, x, math.inf)


def _sin(x):
    return _ieee(math.sin, x, math.nan)


def _cos(x):
    return _ieee(math.cos, x, math.nan)


def _tan(x):
    return _ieee(math.tan, x, math.nan)


def _asin(x):
    return _ieee(math.asin, x, math.nan)


def _acos(x):
    return _ieee(math.acos, x, math.nan)


def _pow(a, b):
    try:
        return math.pow(a, b)
    except OverflowError:
        return math.inf
    except ValueError:
        return math.inf if a == 0.0 else math.nan


def _floor(x):
    return float(math.floor(x)) if math.isfinite(x) else x


def _ceil(x):
    return float(math.ceil(x)) if math.isfinite(x) else x


def _fmod(a, b):
    return _ieee(lambda v: math.fmod(v, b), a, math.nan)


def _fmin(a, b):
    """C's fmin: the other argument when one is nan."""
    return b if (b < a or a != a) else a


def _fmax(a, b):
    """C's fmax: the other argument when one is nan."""
    return b if (b > a or a != a) else a


def _sign(x):
    """CasADi's sign: -1, 1, or x itself (0 and nan)."""
    return -1.0 if x < 0.0 else (1.0 if x > 0.0 else x)
'''


def _constant(value: float) -> str:
    if math.isnan(value):
        return "math.nan"
    if math.isinf(value):
        return "math.inf" if value > 0 else "-math.inf"
    return repr(float(value))


def _usable(ident: str) -> bool:
    """Whether ``ident`` can name a printed function or argument without clashing."""
    return (
        ident.isidentifier()
        and not keyword.iskeyword(ident)
        and not ident.startswith("_")
        and ident not in ("math", "np")
        and re.fullmatch(r"[iow][0-9]+", ident) is None
    )


def python_function(f: ca.Function, name: str, doc: str) -> str:
    """The Python source of ``def name(<f's inputs>)`` computing ``f``'s outputs.

    ``name`` and ``f``'s input names must be Python identifiers (checked); ``doc`` becomes
    the docstring (given as the repr of a string, so nothing in it is code)."""
    g = f if f.is_a("SXFunction") else f.expand()
    ins = [g.name_in(i) for i in range(g.n_in())]
    for ident in (name, *ins):
        if not _usable(ident):
            raise FormationError(
                f"function {f.name()!r}: {ident!r} cannot name a generated Python function or "
                "argument (a Python identifier, not a keyword, not _..., math, np or a name "
                "like w12, i3, o0 of the generated code)"
            )
    lines = [f"def {name}({', '.join(ins)}):", f"    {doc!r}"]
    for i, arg_name in enumerate(ins):
        lines.append(f"    i{i} = _flat({arg_name}, {g.nnz_in(i)})")
    for i in range(g.n_out()):
        lines.append(f"    o{i} = [0.0] * {g.nnz_out(i)}")
    for k in range(g.n_instructions()):
        op = g.instruction_id(k)
        res = g.instruction_output(k)
        arg = g.instruction_input(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{res[0]} = i{arg[0]}[{arg[1]}]")
        elif op == ca.OP_OUTPUT:
            lines.append(f"    o{res[0]}[{res[1]}] = w{arg[0]}")
        elif op == ca.OP_CONST:
            lines.append(f"    w{res[0]} = {_constant(g.instruction_constant(k))}")
        elif op in _BINARY:
            expr = _BINARY[op].format(a=f"w{arg[0]}", b=f"w{arg[1]}")
            lines.append(f"    w{res[0]} = {expr}")
        elif op in _UNARY:
            lines.append(f"    w{res[0]} = {_UNARY[op].format(a=f'w{arg[0]}')}")
        else:
            raise FormationError(
                f"function {f.name()!r}: the operation {_OP_NAMES.get(op, op)} has no Python "
                "printer (runtime/export/py_printer.py)"
            )
    outs = []
    for i in range(g.n_out()):
        rows, cols = g.size_out(i)
        if (rows, cols) == (1, 1):
            outs.append(f"o{i}[0]")
        else:
            outs.append(f"_shaped(o{i}, {rows}, {cols})")
    lines.append(f"    return {outs[0]}" if len(outs) == 1 else f"    return {', '.join(outs)}")
    return "\n".join(lines) + "\n"


#: Input and output conversion of the printed functions.
CONVERSIONS = '''\
def _flat(a, n):
    """An argument's entries as Python floats, column-major (CasADi's order)."""
    v = np.asarray(a, dtype=float).ravel(order="F").tolist()
    if len(v) != n:
        raise ValueError(f"expected {n} entries, got {len(v)}")
    return v


def _shaped(v, rows, cols):
    """Entries in column-major order as a (rows,) or (rows, cols) array."""
    a = np.array(v, dtype=float)
    return a if cols == 1 else a.reshape((rows, cols), order="F")
'''

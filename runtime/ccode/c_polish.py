"""Post-processing of CasADi's C so it compiles clean with ``-Wextra -Werror``,
and so that a ``casadi_real=float`` build really computes in float.

CasADi 3.8's ``CodeGenerator`` has a ``casadi_real`` option but no float mode:
it prints double literals (``1.0000000000000001e-01``, ``1./x``) and calls the
double functions (``sin``, ``sqrt``, ``pow``), so a float build promotes every
operation to double and back (``-Wdouble-promotion`` reports each). It also
leaves parameters unused (``iw``, ``w``, ``mem``; CasADi issues #1875, #2014),
which ``-Wextra -Werror`` rejects. This module rewrites the generated text:

* :func:`silence_unused_parameters` adds ``(void)name;`` for every parameter a
  function body never mentions;
* :func:`make_float` suffixes every floating literal with ``f`` (rounded to the
  nearest float, shortest round-trip digits) and renames every C99 ``<math.h>``
  call to its float variant (``sin`` -> ``sinf``), then verifies that no
  ``double``, no unsuffixed literal and no double math call is left.

Only code is rewritten: comments, string and character literals are masked
first (:func:`mask_non_code`), so ``"CasADi 3.8.2"`` in a comment stays as is.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Callable

from runtime.base.errors import FormationError
from runtime.ccode.reals import check_real

__all__ = [
    "MATH_FUNCTIONS",
    "c_real_literal",
    "check_float_only",
    "make_float",
    "mask_non_code",
    "polish",
    "silence_unused_parameters",
    "to_float32",
]

# C99 <math.h> functions taking/returning double that have an ``f`` variant.
MATH_FUNCTIONS = frozenset(
    """acos acosh asin asinh atan atan2 atanh cbrt ceil copysign cos cosh erf erfc
    exp exp2 expm1 fabs fdim floor fma fmax fmin fmod frexp hypot ldexp lgamma log
    log10 log1p log2 logb modf nearbyint nextafter pow remainder rint round scalbn
    sin sinh sqrt tan tanh tgamma trunc""".split()
)

_NON_CODE = re.compile(
    r"""/\*.*?\*/          # block comment
      | //[^\n]*           # line comment
      | "(?:\\.|[^"\\\n])*"  # string literal
      | '(?:\\.|[^'\\\n])*'  # character literal
    """,
    re.DOTALL | re.VERBOSE,
)
_FLOAT_LITERAL = re.compile(
    r"(?<![\w.])(?:\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])"
)
_MATH_CALL = re.compile(r"\b(" + "|".join(sorted(MATH_FUNCTIONS)) + r")(?=\s*\()")
_FUNCTION_DEF = re.compile(
    r"^[A-Za-z_][\w \t*]*?\b(?P<name>\w+)\((?P<params>[^()]*)\)[ \t]*\{[ \t]*\n", re.MULTILINE
)
_DECLARATION = re.compile(
    r"[ \t]+(?:const[ \t]+)?(?:casadi_real|casadi_int|int|char|float|double)\b[^;=(\n]*;[ \t]*\n"
)


def mask_non_code(text: str) -> str:
    """``text`` with comments and string/char literals blanked (same length and lines)."""
    return _NON_CODE.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


def _replace_in_code(
    text: str, pattern: re.Pattern[str], repl: Callable[[re.Match[str]], str]
) -> str:
    """``pattern.sub(repl, text)`` restricted to the code parts of ``text``."""
    masked = mask_non_code(text)
    pieces: list[str] = []
    last = 0
    for m in pattern.finditer(masked):
        pieces.append(text[last : m.start()])
        pieces.append(repl(m))
        last = m.end()
    pieces.append(text[last:])
    return "".join(pieces)


def _matching_brace(masked: str, open_pos: int) -> int:
    """Index of the ``}`` closing the ``{`` at ``open_pos`` in masked text."""
    depth = 0
    for i in range(open_pos, len(masked)):
        if masked[i] == "{":
            depth += 1
        elif masked[i] == "}":
            depth -= 1
            if depth == 0:
                return i
    raise FormationError("generated C has an unbalanced '{'")


def _parameter_names(params: str) -> list[str]:
    names = []
    for param in params.split(","):
        words = re.findall(r"\w+", param.split("[")[0])
        if words and words != ["void"]:
            names.append(words[-1])
    return names


def silence_unused_parameters(text: str) -> str:
    """Insert ``(void)p;`` after the declarations of every function not using ``p``."""
    masked = mask_non_code(text)
    inserts: list[tuple[int, str]] = []
    for m in _FUNCTION_DEF.finditer(masked):
        body_start = m.end()
        body_end = _matching_brace(masked, masked.rindex("{", m.start(), m.end()))
        body = masked[body_start:body_end]
        unused = [
            p for p in _parameter_names(m.group("params")) if not re.search(rf"\b{p}\b", body)
        ]
        if not unused:
            continue
        pos = body_start
        while (d := _DECLARATION.match(masked, pos)) is not None and d.end() <= body_end:
            pos = d.end()
        inserts.append((pos, "".join(f"  (void){p};\n" for p in unused)))
    for pos, code in reversed(inserts):
        text = text[:pos] + code + text[pos:]
    return text


def to_float32(value: float) -> float:
    """``value`` rounded to the nearest IEEE single (to +-inf beyond its range)."""
    if not math.isfinite(value):
        return value
    try:
        return struct.unpack("f", struct.pack("f", value))[0]
    except OverflowError:
        return math.copysign(math.inf, value)


def c_real_literal(value: float, real: str) -> str:
    """``value`` as a C literal of type ``real``: exact round trip, ``f`` suffix for float.

    Raises :class:`FormationError` for non-finite values and for values that
    overflow or flush to zero in float.
    """
    check_real(real)
    value = float(value)
    if not math.isfinite(value):
        raise FormationError(f"cannot write the non-finite number {value!r} as a C literal")
    if real == "double":
        text = repr(value)
    else:
        single = to_float32(value)
        if math.isinf(single) or (single == 0.0 and value != 0.0):
            raise FormationError(f"the constant {value!r} is out of the range of float")
        text = next(
            t for t in (f"{single:.{p}g}" for p in range(1, 10)) if to_float32(float(t)) == single
        )
    if not re.search(r"[.eE]", text):
        text += ".0"
    return text + ("f" if real == "float" else "")


def make_float(text: str) -> str:
    """CasADi C with ``casadi_real=float`` rewritten to compute in float only."""
    text = _replace_in_code(
        text, _FLOAT_LITERAL, lambda m: c_real_literal(float(m.group(0)), "float")
    )
    text = _replace_in_code(text, _MATH_CALL, lambda m: m.group(1) + "f")
    masked = mask_non_code(text)
    for what, pattern in (
        ("the type double", re.compile(r"\bdouble\b")),
        ("a double literal", _FLOAT_LITERAL),
        ("a double math call", _MATH_CALL),
    ):
        found = pattern.search(masked)
        if found:
            line = masked.count("\n", 0, found.start()) + 1
            raise FormationError(f"float C still uses {what} at line {line}: {found.group(0)!r}")
    return text


def check_float_only(text: str, what: str) -> None:
    """FormationError unless ``text`` (C) has no double type, literal or math call."""
    try:
        if make_float(text) != text:
            raise FormationError("an unsuffixed literal or a double math call is left")
    except FormationError as exc:
        raise FormationError(f"{what}: not float-only: {exc}") from None


def polish(text: str, real: str) -> str:
    """CasADi C made clean for ``-Wextra -Werror``; for ``real='float'`` float only."""
    check_real(real)
    text = silence_unused_parameters(text)
    return make_float(text) if real == "float" else text

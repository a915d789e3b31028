"""The export's two C real types: strict flags, accuracy and the float-only check.

The whole export compiles for ``casadi_real = fsmc_real`` of either type with
CasADi's strict flags plus ``-Wdouble-promotion -Wconversion -Wvla``. The
float build must really compute in float (CasADi prints double literals and
``sin`` rather than ``sinf``): :func:`check_float_only` proves the target's
files use no double. The tolerances bound the C against the Python runtime
(eq. 11-21 evaluated in double).
"""

from __future__ import annotations

from runtime.base.errors import FormationError
from runtime.ccode.c_polish import make_float

REALS = ("double", "float")

#: |s_q| below this leaves sign(s_q) to rounding: such steps are not compared for
#: the sign variants (u jumps by eta G^-1 there). Per real type.
SIGN_MARGIN = {"double": 1e-12, "float": 1e-4}
#: Equivalence tolerance of the C against the Python runtime, relative to
#: ``1 + |reference|`` (u per step; Theta relative to ``1 + max |Theta|``).
TOLERANCE = {"double": 1e-9, "float": 2e-3}


def warning_flags(real: str) -> list[str]:
    """The strict flags every file of the export compiles clean with (both real types)."""
    check_real(real)
    return [
        "-std=c99",
        "-pedantic",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-Wdouble-promotion",
        "-Wconversion",
        "-Wvla",
    ]


def check_real(real: str) -> None:
    """FormationError unless ``real`` is one of :data:`REALS`."""
    if real not in REALS:
        raise FormationError(f"real type must be one of {', '.join(REALS)}, not {real!r}")


#: Files that run on the target: in a float export they must not use double.
FLOAT_ONLY_FILES = (
    "fsmc_controller.h", "fsmc_controller.c", "fsmc_example.c", "fsmc_selftest_data.h"
)


def check_float_only(text: str, what: str) -> None:
    """FormationError unless ``text`` (C) has no double type, literal or math call."""
    try:
        if make_float(text) != text:
            raise FormationError("an unsuffixed literal or a double math call is left")
    except FormationError as exc:
        raise FormationError(f"{what}: not float-only: {exc}") from None


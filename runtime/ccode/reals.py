"""The C real types, their compiler flags and tolerances.

Two real types, :data:`REALS`: ``double`` and ``float``. Two flag sets, one per
family of C the project writes:

- :func:`model_flags`: the generated model C (``generated/<model>/c``, the C
  backend): CasADi's own test flags ``-std=c99 -pedantic -Wall -Wextra
  -Werror``, plus ``-Wdouble-promotion -Wfloat-conversion`` for float, so any
  arithmetic still done in double fails a float build;
- :func:`strict_flags`: the export (``formation export-c``), which compiles for
  ``casadi_real = fsmc_real`` of either type with CasADi's flags plus
  ``-Wdouble-promotion -Wconversion -Wvla``.

The tolerances bound the export's C against the Python runtime (eq. 11-21
evaluated in double). The float export must really compute in float:
:func:`runtime.ccode.c_polish.check_float_only` proves that the files of
:data:`FLOAT_ONLY_FILES` use no double.
"""

from __future__ import annotations

from runtime.base.errors import FormationError

#: The C real types, ``casadi_real`` / ``fsmc_real``.
REALS = ("double", "float")

#: CasADi's test flags, the base of both flag sets.
_CASADI_FLAGS = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror")
#: Added by :func:`model_flags` for a float build.
_MODEL_FLOAT_FLAGS = ("-Wdouble-promotion", "-Wfloat-conversion")
#: Added by :func:`strict_flags` for both real types.
_STRICT_FLAGS = ("-Wdouble-promotion", "-Wconversion", "-Wvla")

#: |s_q| below this leaves sign(s_q) to rounding: such steps are not compared for
#: the sign variants (u jumps by eta G^-1 there). Per real type.
SIGN_MARGIN = {"double": 1e-12, "float": 1e-4}
#: Equivalence tolerance of the C against the Python runtime, relative to
#: ``1 + |reference|`` (u per step; Theta relative to ``1 + max |Theta|``).
TOLERANCE = {"double": 1e-9, "float": 2e-3}

#: Files of the export that run on the target: in a float export they use no double.
FLOAT_ONLY_FILES = (
    "fsmc_controller.h",
    "fsmc_controller.c",
    "fsmc_example.c",
    "fsmc_selftest_data.h",
)


def check_real(real: str) -> None:
    """FormationError unless ``real`` is one of :data:`REALS`."""
    if real not in REALS:
        raise FormationError(f"real type must be one of {', '.join(REALS)}, not {real!r}")


def model_flags(real: str) -> list[str]:
    """The warning flags the generated model C compiles clean with, for ``real``."""
    check_real(real)
    return [*_CASADI_FLAGS, *(_MODEL_FLOAT_FLAGS if real == "float" else ())]


def strict_flags(real: str) -> list[str]:
    """The strict flags every file of the export compiles clean with (both real types)."""
    check_real(real)
    return [*_CASADI_FLAGS, *_STRICT_FLAGS]

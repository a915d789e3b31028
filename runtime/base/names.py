"""C names and the error of a spec that cannot be generated (no SymPy here).

In the base layer, beneath both the derivation and the runtime, so that what renders
C without deriving anything (the export's model C, the C simulation backend) loads no
SymPy; :mod:`derive.codegen.functions` validates specs with them.
"""

from __future__ import annotations

import re

from runtime.base.errors import FormationError

__all__ = ["SpecError", "c_identifier"]


class SpecError(FormationError):
    """A FunctionSpec (or its test points) that cannot be generated: the message says why."""


def c_identifier(name: str) -> str:
    """``name`` made a C identifier: other characters become ``_`` (``l-l`` -> ``l_l``)."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name)
    if not ident or ident[0].isdigit():
        ident = "m_" + ident
    return ident

"""CasADi's C code of one model: all functions in one C file and header, polished.

``casadi.CodeGenerator`` writes ``<prefix>_casadi.c`` and ``.h`` with every
function of the model under a model-prefixed name (``formation_l_l_casadi_G``),
so two models link into one program without clashes; internal symbols get
the same prefix through ``CASADI_PREFIX``. Options: ``casadi_real`` as asked,
``with_header``, no mex, no main, no memory struct: each entry point takes
caller-owned work arrays sized by the header's ``*_SZ_*`` macros, nothing is
malloc'ed. The text is then run through :mod:`runtime.ccode.c_polish` and
prefixed with the do-not-edit banner.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import casadi as ca

from runtime.ccode.c_polish import polish
from runtime.ccode.context import ModelNames

__all__ = ["CASADI_VERSION", "CODEGEN_OPTIONS", "casadi_c_sources"]

#: The installed CasADi's version (banners, manifests and cache keys name it).
CASADI_VERSION: str = ca.CasadiMeta.version()

# Options passed to casadi.CodeGenerator (CasADi 3.8); casadi_real is added per build.
CODEGEN_OPTIONS: dict[str, bool] = {
    "with_header": True,
    "mex": False,
    "main": False,
    "with_mem": False,
    "with_export": True,
    "cpp": False,
    "verbose": True,
}


def _renamed(function: ca.Function, name: str) -> ca.Function:
    """``function`` under the C name ``name`` (same SX graph, same I/O names)."""
    sx_function = function if function.is_a("SXFunction") else function.expand()
    sx_in = sx_function.sx_in()
    return ca.Function(
        name, sx_in, sx_function.call(sx_in), sx_function.name_in(), sx_function.name_out()
    )


def casadi_c_sources(
    functions: Mapping[str, ca.Function],
    order: Sequence[str],
    names: ModelNames,
    *,
    real: str,
    banner: str,
) -> dict[str, str]:
    """``{file name: text}`` of CasADi's C file and header for ``functions`` (in ``order``)."""
    generator = ca.CodeGenerator(names.casadi_base, {**CODEGEN_OPTIONS, "casadi_real": real})
    for name in order:
        generator.add(_renamed(functions[name], names.casadi_function(name)))
    with tempfile.TemporaryDirectory(prefix="casadi-codegen-") as scratch:
        generator.generate(str(scratch) + "/")
        texts = {
            suffix: (Path(scratch) / f"{names.casadi_base}{suffix}").read_text(encoding="utf-8")
            for suffix in (".c", ".h")
        }
    return {
        f"{names.casadi_base}.c": banner + polish(texts[".c"], real),
        f"{names.casadi_base}.h": banner + polish(texts[".h"], real),
    }

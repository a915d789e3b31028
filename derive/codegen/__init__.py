"""Code generation: FunctionSpecs -> CasADi Functions -> generated/<model>/ artifacts.

Modules, one concept each:

- :mod:`~derive.codegen.functions`: specs to named CasADi Functions (CSE), spec validation;
- :mod:`~derive.codegen.artifacts`: :func:`write_artifacts`, the generated folder;
- :mod:`~derive.codegen.casadi_c`: CasADi's C for a model;
- :mod:`~derive.codegen.c_polish`: that C made ``-Wextra``-clean and, for float, float-only;
- :mod:`~derive.codegen.context`: names, prototypes and docs the templates print;
- :mod:`~derive.codegen.selftest_data`: test vectors and CasADi's expected outputs;
- :mod:`~derive.codegen.banner`: the do-not-edit banners (templates: :mod:`derive.templating`);
- :mod:`~derive.codegen.manifest`: manifest.json;
- :mod:`~derive.codegen.atomic_dir`: all-or-nothing replacement of the folder.
"""

from __future__ import annotations

from typing import Any

__all__ = ["SpecError", "build_functions", "c_identifier", "write_artifacts"]

_HOMES = {
    "write_artifacts": "derive.codegen.artifacts",
    "SpecError": "derive.codegen.names",
    "build_functions": "derive.codegen.functions",
    "c_identifier": "derive.codegen.names",
}


def __getattr__(name: str) -> Any:
    """Lazy: ``import derive.codegen.c_polish`` (the C backend) must not load SymPy."""
    if name in _HOMES:
        import importlib

        return getattr(importlib.import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'derive.codegen' has no attribute {name!r}")

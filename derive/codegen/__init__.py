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

from derive.codegen.artifacts import write_artifacts
from derive.codegen.functions import SpecError, build_functions, c_identifier

__all__ = ["SpecError", "build_functions", "c_identifier", "write_artifacts"]

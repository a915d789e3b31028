"""Code generation of the derived model: FunctionSpecs -> CasADi Functions ->
``generated/<model>/`` artifacts.

- :mod:`~derive.codegen.functions`: specs to named CasADi Functions (CSE), spec validation;
- :mod:`~derive.codegen.artifacts`: :func:`~derive.codegen.artifacts.write_artifacts`,
  the generated folder, with the C writers of :mod:`runtime.ccode`;
- :mod:`~derive.codegen.manifest`: ``manifest.json``.
"""

"""FMI co-simulation FMUs of the follower controller and of a scenario's plant.

``formation export-fmu`` writes an FMI 2.0 or 3.0 co-simulation FMU of one follower's
complete controller, the ``fsmc_step`` of the embedded export (eq. 4-7, 11-21; any
scheme and order), or with ``--plant SCENARIO`` of the scenario's team under eq. (3)
with its RK4 inside ``doStep``. One module per concept:

- :mod:`~runtime.export.fmu.variables`: groups of variables, value references, names;
- :mod:`~runtime.export.fmu.controller`: the controller FMU's inputs, outputs and
  parameters;
- :mod:`~runtime.export.fmu.plant`: the plant FMU's, and its Function;
- :mod:`~runtime.export.fmu.headers`: the FMI headers (the installed fmpy's, or the
  user's), the platform folder, the API's unsupported functions;
- :mod:`~runtime.export.fmu.render`: ``modelDescription.xml`` and ``sources/`` from
  ``templates/fmu/``;
- :mod:`~runtime.export.fmu.package`: :func:`export_fmu`, building and zipping.
"""

from runtime.export.fmu.package import FmuResult, export_fmu

__all__ = ["FmuResult", "export_fmu"]

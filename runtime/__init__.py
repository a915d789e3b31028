"""formation-smc's runtime: the paper's controller, plant and scenarios, simulated.

Qian, Tong, Xu, "Robust Multi-robot Formations via Sliding Mode Controller and Fuzzy
Compensator": followers keep a distance l and an angle psi to their leader (eq. 4-6)
under the sliding-mode law of eq. (20), whose fuzzy compensator d_hat (eq. 13) adapts by
eq. (21). This package simulates it from the CasADi Functions that :mod:`derive`
generated, in Python or C, writes logs, metrics, figures and animations, and exports the
controller as embedded C.

The Python API is :mod:`runtime.api` (``from runtime import api as rt``; docs/api.md,
each function with a runnable example):

- scenarios: :func:`load_scenario`, :func:`override_scenario`, :func:`scenario_names`;
- simulation: :func:`simulate_scenario` (one controller, ``backend="python"`` or
  ``"c"``), :func:`compare` (several), :func:`load_model_functions`;
- results: :func:`compute_metrics` (the rows of metrics.json), :func:`plot` (the figures),
  :func:`animate` (MP4 or GIF), :func:`save_results`, :func:`load_log`;
- embedded C: :func:`export_c`;
- campaigns (Monte Carlo draws and grids on Dask): :func:`load_campaign`,
  :func:`run_campaign`.

This package's own module holds only the version (``__version__``, the distribution's
version: pyproject.toml reads it from here): every module of the package imports it, so it
imports none of them (layers import one way, docs/ARCHITECTURE.md), and ``import
runtime.base.errors`` stays free of CasADi, matplotlib and SymPy. The model side (load,
derive, check, generate a model) is :mod:`derive`'s API.
"""

__version__ = "0.1.0"

"""formation-smc's runtime: the paper's controller, plant and scenarios, simulated.

Qian, Tong, Xu, "Robust Multi-robot Formations via Sliding Mode Controller and Fuzzy
Compensator": followers keep a distance l and an angle psi to their leader (eq. 4-6)
under the sliding-mode law of eq. (20), whose fuzzy compensator d_hat (eq. 13) adapts by
eq. (21). This package simulates it from the CasADi Functions that :mod:`derive`
generated, in Python or C, writes logs, metrics, figures and animations, and exports the
controller as embedded C.

The Python API (docs/api.md, each function with a runnable example):

- scenarios: :func:`load_scenario`, :func:`override_scenario`, :func:`scenario_names`;
- simulation: :func:`simulate_scenario` (one controller, ``backend="python"`` or
  ``"c"``), :func:`compare` (several), :func:`load_model_functions`;
- results: :func:`compute_metrics` (the rows of metrics.json), :func:`plot` (the figures),
  :func:`animate` (MP4 or GIF), :func:`save_results`, :func:`load_log`;
- embedded C: :func:`export_c`;
- campaigns (Monte Carlo draws and grids on Dask): :func:`load_campaign`,
  :func:`run_campaign`.

These names are loaded from :mod:`runtime.api` on first use (PEP 562), so that
``import runtime.base.errors`` and every other light import stays free of CasADi,
matplotlib and SymPy. The model side (load, derive, check, generate a model) is
:mod:`derive`'s API.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__all__ = [
    "BACKENDS",
    "VARIANTS",
    "Campaign",
    "ExportResult",
    "FormationError",
    "ModelFunctions",
    "Run",
    "Scenario",
    "SimulationLog",
    "animate",
    "compare",
    "export_c",
    "load_campaign",
    "load_log",
    "load_model_functions",
    "load_scenario",
    "compute_metrics",
    "override_scenario",
    "plot",
    "run_campaign",
    "save_results",
    "scenario_names",
    "simulate_scenario",
]

if TYPE_CHECKING:
    from runtime.api import (
        BACKENDS,
        VARIANTS,
        Campaign,
        ExportResult,
        FormationError,
        ModelFunctions,
        Run,
        Scenario,
        SimulationLog,
        animate,
        compare,
        compute_metrics,
        export_c,
        load_campaign,
        load_log,
        load_model_functions,
        load_scenario,
        override_scenario,
        plot,
        run_campaign,
        save_results,
        scenario_names,
        simulate_scenario,
    )


def __getattr__(name: str) -> Any:
    """The API's names, from :mod:`runtime.api` on first use (PEP 562)."""
    if name in __all__:
        return getattr(importlib.import_module("runtime.api"), name)
    raise AttributeError(f"module 'runtime' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])

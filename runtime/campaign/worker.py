"""What a Dask worker runs: one draw of a campaign under each of its controllers.

:func:`run_draw` parses the draw's scenario text (:func:`runtime.scenario.spec.parse_scenario`),
simulates it once per controller (:func:`runtime.sim.simulate.simulate`, the Python or the C
backend) and returns one row per run: how the run ended, its wall time, the ``Delta`` of
eq. (30) it drew and its metrics (:func:`runtime.results.metrics.follower_metrics`), each per
follower (``rms_l.f2``) and for the worst follower (``rms_l``, the largest over the
followers), and the peaks of ``|u|`` over the whole run (:func:`peak_inputs`:
``peak_alpha``, ``peak_beta``). A run that raises is a row with its error, never an
exception: the other controllers of the draw still run. The model's CasADi Functions are
loaded once per worker process (:data:`_FUNCTIONS`); the C backend keeps its compiled
library loaded per process (:mod:`runtime.sim.csim`), one library for every draw of a
campaign, built once beforehand by :func:`warm_c_library`.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from dataclasses import dataclass

import numpy as np

from runtime.model.functions import ModelFunctions
from runtime.model.loader import load_model
from runtime.results.metrics import follower_metrics
from runtime.scenario.spec import Scenario, parse_scenario
from runtime.sim.simulate import simulate

_FUNCTIONS: dict[str, ModelFunctions] = {}
#: Longest error text kept in a row.
ERROR_CHARS = 2000


@dataclass(frozen=True)
class Task:
    """One draw to run: what :func:`run_draw` needs, and the run key of each controller."""

    point: int
    draw: int
    seed: int
    scenario_text: str
    source: str
    backend: str
    #: (controller, run key) pairs
    runs: tuple[tuple[str, str], ...]
    #: The plant of the runs (None: the scenario's ``plant``).
    plant: str | None = None


def functions(model: str) -> ModelFunctions:
    """The model's Functions, loaded once per process."""
    if model not in _FUNCTIONS:
        _FUNCTIONS[model] = load_model(model).model_functions
    return _FUNCTIONS[model]


def metric_columns(scenario: Scenario, metrics: dict[str, np.ndarray]) -> dict[str, float]:
    """``{metric: worst over followers, metric.f<id>: value}`` (NaN-aware maximum)."""
    out: dict[str, float] = {}
    for name, values in metrics.items():
        arr = np.asarray(values, dtype=float)
        finite = arr[~np.isnan(arr)]
        out[name] = float(finite.max()) if finite.size else float("nan")
        for fid, v in zip(scenario.follower_ids, arr.tolist(), strict=True):
            out[f"{name}.f{fid}"] = float(v)
    return out


def peak_inputs(u: np.ndarray) -> dict[str, np.ndarray]:
    """``peak_alpha``, ``peak_beta``: each follower's largest ``|u|`` of each channel
    (eq. 20) over the whole run, from the log's ``u`` ``(n, F, 2)``."""
    if u.shape[0] == 0:
        return {}
    with np.errstate(all="ignore"):
        peak = np.max(np.abs(u), axis=0)
    return {"peak_alpha": peak[:, 0], "peak_beta": peak[:, 1]}


def _error(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}"
    tb = traceback.extract_tb(exc.__traceback__)
    if tb:
        last = tb[-1]
        text += f" (at {last.filename.rsplit('/', 1)[-1]}:{last.lineno})"
    return text[:ERROR_CHARS]


def base_row(task: Task, controller: str, key: str) -> dict[str, object]:
    """The columns every row has, before the run."""
    return {
        "run_key": key,
        "point": task.point,
        "draw": task.draw,
        "seed": task.seed,
        "controller": controller,
        "backend": task.backend,
        "plant": None,
        "completed": False,
        "stop_reason": None,
        "stop_time": None,
        "simulated_time": 0.0,
        "wall_time": 0.0,
        "error": None,
    }


def warm_c_library(scenario_text: str, source: str, controller: str) -> None:
    """Build (or load) the C backend's library of a campaign's scenario once, before the
    workers start: with the cache shared, each worker then loads it instead of compiling
    it (one library serves every draw: the C backend takes a run's values at run time)."""
    scenario = parse_scenario(scenario_text, source)
    one_period = dataclasses.replace(scenario, duration=scenario.controller_period)
    simulate(one_period, controller, functions(scenario.model), progress=False, backend="c")


def run_draw(task: Task) -> list[dict[str, object]]:
    """The rows of one draw: one per controller of ``task.runs`` (module docstring)."""
    rows = []
    try:
        scenario = parse_scenario(task.scenario_text, task.source)
        funcs = functions(scenario.model)
    except Exception as exc:  # the draw's scenario cannot run: every controller's row says why
        return [base_row(task, c, k) | {"error": _error(exc)} for c, k in task.runs]
    for controller, key in task.runs:
        row = base_row(task, controller, key) | {"plant": task.plant or scenario.plant}
        start = time.perf_counter()
        try:
            run = simulate(
                scenario, controller, funcs, progress=False, backend=task.backend,
                plant=task.plant,
            )  # fmt: skip
            with np.errstate(all="ignore"):
                metrics = follower_metrics(run.log) if run.log.n_samples > 1 else {}
            row |= {
                "completed": run.completed,
                "stop_reason": run.stop.reason if run.stop else None,
                "stop_time": float(run.stop.time) if run.stop else None,
                "simulated_time": float(run.log.t[-1]) if run.log.n_samples else 0.0,
            }
            for rid, (eps, eps_p) in zip(scenario.robot_ids, run.delta.tolist(), strict=True):
                row[f"delta.r{rid}.eps"] = float(eps)
                row[f"delta.r{rid}.eps_prime"] = float(eps_p)
            row["delta.max_abs"] = float(np.max(np.abs(run.delta)))
            row |= metric_columns(scenario, metrics)
            row |= metric_columns(scenario, peak_inputs(run.log.u))
        except Exception as exc:
            row["error"] = _error(exc)
        row["wall_time"] = time.perf_counter() - start
        rows.append(row)
    return rows

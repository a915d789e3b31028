"""Writing a scenario's results: logs (NPZ), metrics.json, figures (PNG)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from runtime.base.errors import FormationError
from runtime.base.paths import display_path
from runtime.metrics import metrics_table
from runtime.simulate import Run


def save_log(run: Run, path: Path) -> Path:
    """The run's log as NPZ, ``numpy.load``-able (arrays as logged; strings as 0-d arrays).

    Stored, not deflated: doubles of a 20 s log deflate by about 10 % at a cost of
    about 0.2 s per run. Written under a temporary name and renamed, so a log file
    is never half-written.
    """
    arrays: dict[str, Any] = {k: np.asarray(v) for k, v in run.log.items()}
    arrays["delta"] = run.delta
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as handle:
        np.savez(handle, **arrays)
    tmp.replace(path)
    return path


def scenario_metrics(runs: dict[str, Run]) -> dict:
    """metrics.json content: per controller and follower, plus how each run ended."""
    logs = {name: run.log for name, run in runs.items() if run.log["t"].size > 1}
    return {
        "scenario": next(iter(runs.values())).scenario,
        "runs": {
            name: {
                "completed": run.completed,
                "stop": run.stop.to_json() if run.stop else None,
                "seconds": round(run.seconds, 3),
                "simulated_time": float(run.log["t"][-1]) if run.log["t"].size else 0.0,
                "delta": run.delta.tolist(),
            }
            for name, run in runs.items()
        },
        "metrics": metrics_table(logs) if logs else [],
    }


def write_results(runs: dict[str, Run], out: Path, *, figures_too: bool = True) -> dict:
    """Logs, metrics.json and (optionally) the figures of one scenario into ``out``."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FormationError(f"cannot create output folder {out}: {exc.strerror}") from None
    files = []
    for name, run in runs.items():
        files.append(save_log(run, out / f"log-{name}.npz"))
    metrics = scenario_metrics(runs)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    logs = {name: run.log for name, run in runs.items() if run.log["t"].size > 1}
    if figures_too and logs:
        from runtime import figures  # matplotlib, only when drawing

        prefix = next(iter(runs.values())).scenario
        files += figures.render_all(logs, out, prefix=prefix)
    metrics["files"] = [display_path(p) for p in [*files, out / "metrics.json"]]
    return metrics

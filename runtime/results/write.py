"""Writing a scenario's results: logs (NPZ, :meth:`runtime.team.log.SimulationLog.to_npz`),
metrics.json, figures (PNG)."""

from __future__ import annotations

from pathlib import Path

from runtime.base import strict_json
from runtime.base.errors import FormationError
from runtime.base.paths import display_path
from runtime.base.strict_json import strict_document
from runtime.model.facts import model_facts
from runtime.results.metrics import METRIC_DEFINITIONS, metrics_table, windowed_metrics
from runtime.scenario.conditions import effective_conditions
from runtime.sim.simulate import Run


def run_identity(runs: dict[str, Run]) -> dict:
    """What the runs were: ``model`` (:meth:`runtime.model.facts.ModelFacts.to_json`, with
    ``model_ll`` for a team with l-l followers), ``conditions``
    (:func:`runtime.scenario.conditions.effective_conditions`: the disturbance, Delta and
    imperfections as run, defaults included) and the definition of every metric."""
    settings = next(iter(runs.values())).settings
    out: dict = {"metric_definitions": dict(METRIC_DEFINITIONS)}
    if settings is not None:
        out["model"] = model_facts(settings.model, settings.radius).to_json()
        if settings.has_ll:
            out["model_ll"] = model_facts(settings.model_ll, settings.radius).to_json()
        out["conditions"] = effective_conditions(settings)
    return out


def scenario_metrics(runs: dict[str, Run]) -> dict:
    """metrics.json content: what the runs were (:func:`run_identity`), per controller and
    follower how each run ended, and (``windowed``) the RMS formation error over
    consecutive windows per controller (:func:`runtime.results.metrics.windowed_metrics`)."""
    logs = {name: run.log for name, run in runs.items() if run.log.n_samples > 1}
    return {
        **run_identity(runs),
        "scenario": next(iter(runs.values())).scenario,
        "runs": {
            name: {
                "completed": run.completed,
                "stop": run.stop.to_json() if run.stop else None,
                "seconds": round(run.seconds, 3),
                "simulated_time": float(run.log.t[-1]) if run.log.n_samples else 0.0,
                "delta": run.delta.tolist(),
                "plant": run.plant,
                **({"cost": run.cost} if run.cost else {}),
            }
            for name, run in runs.items()
        },
        "metrics": metrics_table(logs) if logs else [],
        "windowed": {name: windowed_metrics(log) for name, log in logs.items()},
    }


def write_results(
    runs: dict[str, Run],
    out: Path,
    *,
    figures_too: bool = True,
    shown_as: Path | None = None,
    animate: bool = False,
    figure_names: tuple[str, ...] | None = None,
) -> dict:
    """Logs, metrics.json and (optionally) the figures of one scenario into ``out`` (all of
    :data:`runtime.results.figures.FIGURES`, or those of ``figure_names``); with
    ``animate``, ``<scenario>_animation.mp4`` of the ``ra-smc`` run (else the first); for
    runs on MuJoCo, the team's MJCF as ``<scenario>-mujoco.xml`` (open it in MuJoCo's
    viewer: ``python -m mujoco.viewer --mjcf=FILE``).

    ``out`` is usually the private folder of :func:`runtime.base.owned_dir.owned_dir`;
    ``shown_as`` is where it ends up, the folder ``metrics["files"]`` names.
    """
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FormationError(f"cannot create output folder {out}: {exc.strerror}") from None
    files = []
    for name, run in runs.items():
        files.append(run.log.to_npz(out / f"log-{name}.npz"))
    mjcf = next((run.mjcf for run in runs.values() if run.mjcf), None)
    if mjcf is not None:  # the team of a MuJoCo run (its Delta is every controller's)
        files.append(out / f"{run.scenario}-mujoco.xml")
        files[-1].write_text(mjcf)
    metrics = scenario_metrics(runs)
    metrics = strict_document(metrics)  # strict JSON: the NPZ logs are the exact record
    (out / "metrics.json").write_text(strict_json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    logs = {name: run.log for name, run in runs.items() if run.log.n_samples > 1}
    if figures_too and logs:
        from runtime.results import figures  # matplotlib, only when drawing

        prefix = next(iter(runs.values())).scenario
        model = metrics.get("model")
        note = (
            f"model {model['name']} (sha256 {(model['source_sha256'] or '?')[:12]})"
            if model
            else None
        )
        files += figures.render_all(logs, out, prefix=prefix, note=note, only=figure_names)
    if animate and logs:
        from runtime.results.animation import write_animation  # matplotlib, only when drawing

        main = logs.get("ra-smc", next(iter(logs.values())))
        files.append(write_animation(main, out / f"{main.scenario}_animation.mp4"))
    final = out if shown_as is None else shown_as
    metrics["files"] = [
        display_path(final / p.relative_to(out)) for p in [*files, out / "metrics.json"]
    ]
    return metrics

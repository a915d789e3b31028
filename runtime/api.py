"""The runtime's Python API: scenarios, simulation (Python or C backend), metrics,
figures, animations and the embedded C export, for notebooks and scripts.

Import it as ``from runtime import api as rt`` (``rt.simulate_scenario(...)``); it loads
CasADi, which ``import runtime`` alone does not. The model side (load, derive, check and generate a
model, SymPy) is the :mod:`derive` package's API. docs/api.md walks through both;
docs/examples/quickstart.ipynb is a notebook that uses them.

A typical session (every function's Examples section is run by the test suite)::

    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=0.5)
    >>> runs = rt.compare(sc, ("ra-smc", "smc"))
    >>> rows = rt.compute_metrics(runs)
    >>> sorted({r["controller"] for r in rows})
    ['ra-smc', 'smc']

Campaigns (many runs over drawn parameters, on Dask) are :func:`load_campaign` and
:func:`run_campaign`.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path

from runtime.base.errors import FormationError
from runtime.base.owned_dir import owned_dir
from runtime.campaign.execute import run_campaign as _run_campaign
from runtime.campaign.spec import Campaign
from runtime.campaign.spec import load_campaign as _load_campaign
from runtime.control.sliding_mode import VARIANTS
from runtime.export.export import ExportResult
from runtime.export.export import export_c as _export_c
from runtime.model.facts import model_facts
from runtime.model.functions import ModelFunctions
from runtime.model.functions import load_model_functions as _load_model_functions
from runtime.results.metrics import metrics_table
from runtime.results.write import write_results
from runtime.scenario.conditions import ignored_by_model
from runtime.scenario.spec import Scenario
from runtime.scenario.spec import load_scenario as _load_scenario
from runtime.scenario.spec import scenario_names as _scenario_names
from runtime.sim.simulate import BACKENDS, Run, simulate, with_overrides
from runtime.team.log import SimulationLog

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


def scenario_names() -> list[str]:
    """The names of the shipped scenarios (the paper's §4 and more), sorted.

    Returns
    -------
    list of str

    Examples
    --------
    >>> from runtime import api as rt
    >>> [n for n in rt.scenario_names() if n.endswith("circle")]
    ['line-circle', 'robotarium-line-circle', 'triangle-circle']
    """
    return _scenario_names()


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario file (TOML), validated.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped scenario by name (``"line-circle"``, see :func:`scenario_names`) or the
        path of a scenario file.

    Returns
    -------
    Scenario
        The frozen, validated scenario (leader, followers, uncertainties of eq. 30-31,
        timing, gains of §4).

    Raises
    ------
    FormationError
        Unknown name; a malformed file (the message names the file and the key).

    Examples
    --------
    >>> from runtime import api as rt
    >>> sc = rt.load_scenario("line-circle")
    >>> sc.name, sc.follower_ids, sc.duration
    ('line-circle', (2, 3), 20.0)
    """
    return _load_scenario(name_or_path)


def override_scenario(
    scenario: Scenario,
    *,
    duration: float | None = None,
    dt: float | None = None,
    seed: int | None = None,
    model: str | None = None,
) -> Scenario:
    """The scenario with its horizon, plant step, Delta seed or model replaced.

    The same checks as ``formation simulate --duration/--dt/--seed``, worded for these
    keyword arguments. For any other field,
    :func:`dataclasses.replace` works on the frozen :class:`Scenario`.

    Parameters
    ----------
    scenario : Scenario
        What :func:`load_scenario` returned.
    duration : float, optional
        Simulated time [s], finite and > 0.
    dt : float, optional
        Plant integration step [s]; the controller period must be a whole multiple of it.
    seed : int, optional
        Seed of the parameter-variation draws Delta (eq. 30), >= 0.
    model : str, optional
        Name of the generated model whose functions the run uses (e.g. one written by
        :func:`dv.generate_model`).

    Returns
    -------
    Scenario

    Examples
    --------
    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-sine"), duration=2, seed=3)
    >>> sc.duration, sc.delta.seed
    (2.0, 3)
    >>> rt.override_scenario(sc, duration=-1)
    Traceback (most recent call last):
    ...
    runtime.base.errors.FormationError: duration must be a finite number > 0, got -1
    """
    out = with_overrides(scenario, duration=duration, dt=dt, seed=seed, prefix="")
    if model is not None:
        out = dataclasses.replace(out, model=str(model))
    return out


def load_model_functions(model: str, root: Path | str | None = None) -> ModelFunctions:
    """The CasADi Functions of a generated model (eq. 3, 4-6, 8 and G^{-1} of Remark 4).

    Parameters
    ----------
    model : str
        The model's name (``"paper"``).
    root : Path or str, optional
        A folder holding ``<model>/casadi/``, such as the ``out`` parent of
        :func:`dv.generate_model`; default: the shipped models, then
        ``$FORMATION_DATA/generated/``.

    Returns
    -------
    ModelFunctions

    Examples
    --------
    >>> from runtime import api as rt
    >>> f = rt.load_model_functions("paper")
    >>> f.G_inv.name_out()
    ['G_inv']
    """
    return _load_model_functions(model, None if root is None else Path(root))


def _scenario_of(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else _load_scenario(scenario)


def simulate_scenario(
    scenario: Scenario | str | Path,
    controller: str = "ra-smc",
    *,
    backend: str = "python",
    model_functions: ModelFunctions | None = None,
    log_every: int = 1,
    progress: bool = False,
    plant: str | None = None,
) -> Run:
    """Simulate one scenario under one controller.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A loaded scenario, or a name or path for :func:`load_scenario`.
    controller : str
        One of :data:`VARIANTS`: ``"ra-smc"`` (eq. 20 with the fuzzy compensator of
        eq. 13, 21), ``"smc"`` (eq. 20 with d_hat = 0), ``"ra-smc-sat"`` (boundary layer),
        ``"ra-smc-ff"`` (the nominal d_0 of eq. 7-8 fed forward).
    backend : {"python", "c", "pil"}
        One of :data:`BACKENDS`: ``"python"``: CasADi's virtual machine; ``"c"``: the whole
        loop in C (compiled on first use into ``$FORMATION_CACHE``), the same log bit for
        bit; ``"pil"``: each follower's controller on an emulated Cortex-M4 (QEMU).
    model_functions : ModelFunctions, optional
        Functions of :func:`load_model_functions` (default: those of ``scenario.model``);
        the Python backend only.
    log_every : int
        Keep every k-th controller period in the log.
    progress : bool
        Print a progress bar on stderr.
    plant : {"model", "mujoco"}, optional
        The robots (default: the scenario's ``plant``): ``"model"``, eq. (3);
        ``"mujoco"``, wheels, castors and contacts on MuJoCo (docs/physics.md; the Python
        backend; the run's ``.mjcf`` is the team's MJCF, ``.cost`` where its time went).

    Returns
    -------
    Run
        ``.log`` (a :class:`SimulationLog`), ``.stop`` (None when it completed, else the
        reason, time and follower), ``.seconds``, ``.plant``.

    Examples
    --------
    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=2)
    >>> run = rt.simulate_scenario(sc, "ra-smc")
    >>> run.completed, run.log.n_samples, run.log.l.shape
    (True, 2000, (2000, 2))
    >>> c = rt.simulate_scenario(sc, "ra-smc", backend="c")
    >>> bool((c.log.q == run.log.q).all())
    True
    """
    sc = _scenario_of(scenario)
    if model_functions is None:  # the caller's functions need not be the scenario's model
        _warn_ignored(sc)
    return _simulate_one(sc, controller, backend, model_functions, log_every, progress, plant)


def _warn_ignored(sc: Scenario) -> None:
    """A :class:`UserWarning` for each scenario value the model ignores
    (:func:`runtime.scenario.conditions.ignored_by_model`)."""
    for message in ignored_by_model(sc, model_facts(sc.model, sc.radius)):
        warnings.warn(message, UserWarning, stacklevel=3)


def _simulate_one(
    sc: Scenario,
    controller: str,
    backend: str,
    model_functions: ModelFunctions | None,
    log_every: int,
    progress: bool,
    plant: str | None = None,
) -> Run:
    if model_functions is not None and backend != "python":
        raise FormationError("model_functions applies to the Python backend only")
    return simulate(
        sc,
        controller,
        model_functions,
        progress=progress,
        backend=backend,
        log_every=log_every,
        plant=plant,
    )


def compare(
    scenario: Scenario | str | Path,
    controllers: Iterable[str] = VARIANTS,
    *,
    backend: str = "python",
    model_functions: ModelFunctions | None = None,
    log_every: int = 1,
) -> dict[str, Run]:
    """Simulate one scenario under several controllers (the same Delta draws for each).

    Parameters
    ----------
    scenario : Scenario, str or Path
        As for :func:`simulate_scenario`.
    controllers : iterable of str
        Names from :data:`VARIANTS` (default: all of them).
    backend, model_functions, log_every
        As for :func:`simulate_scenario`.

    Returns
    -------
    dict of str to Run
        Controller name to its run, in the order given.

    Examples
    --------
    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=2)
    >>> runs = rt.compare(sc, ("ra-smc", "smc"))
    >>> list(runs), all(r.completed for r in runs.values())
    (['ra-smc', 'smc'], True)
    """
    sc = _scenario_of(scenario)
    if model_functions is None:  # the caller's functions need not be the scenario's model
        _warn_ignored(sc)
    return {
        c: _simulate_one(sc, c, backend, model_functions, log_every, False) for c in controllers
    }


def load_campaign(name_or_path: str | Path, **changes: object) -> Campaign:
    """A campaign file (``formation campaign``'s, README "Robustness campaigns"), checked.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped campaign's name (``runtime/campaigns/<name>.toml``) or a path.
    **changes
        Fields of :class:`Campaign` to replace, e.g. ``draws=2`` or ``controllers=("smc",)``.

    Returns
    -------
    Campaign

    Examples
    --------
    >>> from runtime import api as rt
    >>> c = rt.load_campaign("robustness")
    >>> c.scenario_name, c.controllers, c.draws, c.n_runs
    ('line-circle', ('ra-smc', 'smc'), 1000, 2000)
    >>> rt.load_campaign("robustness", draws=3).n_runs
    6
    """
    campaign = _load_campaign(name_or_path)
    try:
        return dataclasses.replace(campaign, **changes)  # type: ignore[arg-type]
    except TypeError as exc:
        raise FormationError(f"load_campaign: {exc}") from None


def run_campaign(
    campaign: Campaign | str | Path,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = False,
) -> dict:
    """Run a campaign on Dask and write ``out/`` (``runs.parquet``, ``summary.json``,
    ``report.html``); what is already in ``out/`` from the same campaign is reused.

    Call it under ``if __name__ == "__main__":`` in a script: the local cluster starts
    worker processes.

    Parameters
    ----------
    campaign : Campaign, str or Path
        From :func:`load_campaign`, or a name or path for it.
    out : str or Path
        The output folder (owned through its manifest, as ``formation campaign --out``).
    workers : int, optional
        Local workers (default: one per core), all listening on 127.0.0.1.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of an existing Dask scheduler instead of a local cluster.
    force, progress
        Replace a folder the tool did not write; draw a progress bar on stderr.

    Returns
    -------
    dict
        The summary (``summary.json``): per grid point and controller, success rate,
        metric quantiles and paired win rates.

    Examples
    --------
    >>> from runtime import api as rt
    >>> c = rt.load_campaign("robustness", draws=2, backend="python")
    >>> c = dataclasses.replace(c, base={**c.base, "duration": 0.5})
    >>> summary = rt.run_campaign(c, "study", workers=1)
    >>> summary["runs"], summary["errors"]
    (4, 0)
    >>> sorted(p.name for p in Path("study").iterdir() if not p.name.startswith("."))
    ['campaign.toml', 'report.html', 'runs.parquet', 'summary.json', 'worst']
    """
    spec = campaign if isinstance(campaign, Campaign) else _load_campaign(campaign)
    return _run_campaign(
        spec,
        Path(out),
        workers=workers,
        scheduler=scheduler,
        force=force,
        progress=progress,
        command="rt.run_campaign",
    )


def _logs(runs: Mapping[str, Run | SimulationLog]) -> dict[str, SimulationLog]:
    return {k: (v.log if isinstance(v, Run) else v) for k, v in runs.items()}


def compute_metrics(
    runs: Mapping[str, Run | SimulationLog], window: str = "second-half"
) -> list[dict[str, float | str | int]]:
    """The rows of ``metrics.json``: one per controller and follower.

    Parameters
    ----------
    runs : mapping of str to Run or SimulationLog
        What :func:`compare` returned, or logs by controller name.
    window : {"second-half", "all"}
        Samples over which the errors, chattering and d ratios are taken.

    Returns
    -------
    list of dict
        ``controller``, ``follower`` and every metric: ``rms_l`` [m] and ``rms_psi``
        [rad] of the formation error e = [l - l^d, wrap(psi - psi^d)], ``peak_*``,
        ``iae_*``, ``rms_u``, ``chatter_alpha``/``chatter_beta`` (total variation of the
        input per second), ``d_ratio_1``/``d_ratio_2`` = RMS(d_hat - d) / RMS(d)
        (0: d_hat tracks the d of eq. 8 exactly; 1: no better than d_hat = 0).

    Examples
    --------
    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=2)
    >>> rows = rt.compute_metrics(rt.compare(sc, ("ra-smc", "smc")))
    >>> [(r["controller"], r["follower"]) for r in rows]
    [('ra-smc', 2), ('ra-smc', 3), ('smc', 2), ('smc', 3)]
    >>> [r["d_ratio_1"] for r in rows if r["controller"] == "smc"]
    [1.0, 1.0]
    """
    return metrics_table(_logs(runs), window)


def plot(
    runs: Mapping[str, Run | SimulationLog], out_dir: Path | str, *, prefix: str | None = None
) -> list[Path]:
    """Every figure of a comparison as PNG files (the report's figures).

    Parameters
    ----------
    runs : mapping of str to Run or SimulationLog
        What :func:`compare` returned.
    out_dir : Path or str
        Folder to write into (created).
    prefix : str, optional
        File-name prefix (default: the scenario's name).

    Returns
    -------
    list of Path
        ``<prefix>_trajectory.png``, ``_formation_shape``, ``_formation_states``,
        ``_controls``, ``_sliding_surfaces``, ``_compensator``.

    Examples
    --------
    >>> import tempfile
    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=2)
    >>> runs = rt.compare(sc, ("ra-smc", "smc"))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     [p.name for p in rt.plot(runs, d)][:2]
    ['line-circle_trajectory.png', 'line-circle_formation_shape.png']
    """
    from runtime.results import figures  # matplotlib, only when drawing

    logs = _logs(runs)
    name = prefix or next(iter(logs.values())).scenario
    return figures.render_all(logs, Path(out_dir), prefix=name)


def animate(
    run: Run | SimulationLog,
    path: Path | str,
    *,
    fps: int = 20,
    max_frames: int = 200,
) -> Path:
    """An MP4 or GIF of the formation moving: robots with headings, links, trails, time.

    Parameters
    ----------
    run : Run or SimulationLog
        One run.
    path : Path or str
        ``.mp4`` (H.264 through the ffmpeg that imageio-ffmpeg ships) or ``.gif``.
    fps : int
        Frames per second of the file.
    max_frames : int
        Most frames: a long run is decimated, so the file's size is bounded.

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=2)
    >>> run = rt.simulate_scenario(sc)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = rt.animate(run, pathlib.Path(d) / "a.gif", max_frames=10)
    ...     p.read_bytes()[:6]
    b'GIF89a'
    """
    from runtime.results.animation import write_animation  # matplotlib, only when drawing

    log = run.log if isinstance(run, Run) else run
    return write_animation(log, Path(path), fps=fps, max_frames=max_frames)


def save_results(
    runs: Mapping[str, Run], out_dir: Path | str, *, figures: bool = True, force: bool = False
) -> dict:
    """Write logs (NPZ), ``metrics.json`` and figures as ``formation simulate`` does.

    The folder is the tool's own: replaced as a whole when complete, and only if every
    file in it was written by formation-smc (``force`` replaces it anyway).

    Parameters
    ----------
    runs : mapping of str to Run
        What :func:`compare` returned.
    out_dir : Path or str
        Output folder.
    figures : bool
        Also render the PNG figures.
    force : bool
        Replace ``out_dir`` even when it holds files formation-smc did not write.

    Returns
    -------
    dict
        The content of ``metrics.json`` plus ``files``, the files written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=2)
    >>> runs = rt.compare(sc, ("ra-smc",))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     m = rt.save_results(runs, pathlib.Path(d) / "lc", figures=False)
    ...     log = rt.load_log(pathlib.Path(d) / "lc" / "log-ra-smc.npz")
    >>> m["runs"]["ra-smc"]["completed"], log.controller
    (True, 'ra-smc')
    """
    out = Path(out_dir)
    first = next(iter(runs.values()), None)
    if first is None:
        raise FormationError("save_results: no runs to write")
    command = f"rt.save_results({first.scenario!r}, {sorted(runs)!r})"
    with owned_dir(out, command=command, force=force) as staging:
        return write_results(dict(runs), staging, figures_too=figures, shown_as=out)


def load_log(path: Path | str) -> SimulationLog:
    """Read a run's log (``log-<controller>.npz`` of ``formation simulate``).

    Parameters
    ----------
    path : Path or str

    Returns
    -------
    SimulationLog
        Sample times, poses, rates and per follower l, psi, s, u, d, d_hat (the layout is
        documented in :class:`SimulationLog`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from runtime import api as rt
    >>> sc = rt.override_scenario(rt.load_scenario("line-circle"), duration=2)
    >>> run = rt.simulate_scenario(sc)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     back = rt.load_log(run.log.to_npz(pathlib.Path(d) / "log.npz"))
    >>> bool((back.u == run.log.u).all())
    True
    """
    return SimulationLog.from_npz(path)


def export_c(
    out_dir: Path | str,
    *,
    scenario: Scenario | str | Path | None = None,
    model: str | Path | None = None,
    real: str = "double",
    verify: bool = True,
    force: bool = False,
) -> ExportResult:
    """Export the follower controller (eq. 13, 16, 20, 21) as embedded C99.

    Parameters
    ----------
    out_dir : Path or str
        Output folder (replaced as a whole, only when complete and the tool's own).
    scenario : Scenario, str or Path, optional
        Whose gains become ``fsmc_default_config``: a :class:`Scenario` of
        :func:`load_scenario` or :func:`override_scenario`, a name or a path (default
        ``line-circle``).
    model : str or Path, optional
        The model (a shipped name, a model file, a generated folder); default the
        scenario's. When given it replaces the scenario's own, as in
        :func:`simulate_scenario` on a scenario whose ``model`` is changed.
    real : {"double", "float"}
        C floating-point type.
    verify : bool
        Build the export with its own Makefile and run its self-test first.
    force : bool
        Replace ``out_dir`` even when it holds files formation-smc did not write.

    Returns
    -------
    ExportResult
        ``files``, ``sizes`` (bytes of the C structs), ``verified``, ``selftest_output``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from runtime import api as rt
    >>> with tempfile.TemporaryDirectory() as d:
    ...     res = rt.export_c(pathlib.Path(d) / "fsmc")
    >>> res.verified, "fsmc_controller.c" in res.files
    (True, True)
    """
    return _export_c(
        Path(out_dir),
        model=model,
        scenario=scenario,
        real=real,
        verify=verify,
        command="rt.export_c",
        force=force,
    )

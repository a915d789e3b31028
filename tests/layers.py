"""The import-layer contract of derive/ and runtime/, as data (docs/ARCHITECTURE.md).

Each layer names its modules (dotted patterns: ``runtime.ccode.*`` is that package and
everything in it) and the layers it may import; a module may always import modules of
its own layer. ``tests/tool/test_architecture.py`` checks every module of the tree
against it, that no module imports one that imports it back (no import cycle), and that
the modules column of docs/ARCHITECTURE.md lists exactly the modules of the tree.

The runtime's layers follow the data of a run down the stack:

    base < ccode < model < control < scenario < team < fsmc < sim
         < results < report;  export and campaign beside results, on sim

a scenario (``scenario``) and a model (``model``) become a run plan, which a backend
(``sim``) runs with the team's step (``team``, the control law of ``control``, the
controller's C of ``fsmc``) into a log (``team.log``), which ``results`` writes and
``report`` sets beside the paper. The api (``runtime.api``) sits on all of them; derive
sits beside them on base and ccode only; cli, the one composition point, sits on
everything.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Layer:
    """One layer: its name, the module patterns it owns, the layers beneath it."""

    name: str
    modules: tuple[str, ...]
    may_import: tuple[str, ...]
    what: str


_CORE = ("base", "ccode", "model", "control", "scenario", "team")

LAYERS: tuple[Layer, ...] = (
    Layer(
        "base",
        ("runtime", "runtime.base.*"),
        (),
        "the runtime package (imports nothing: every module runs it first); errors, paths, "
        "angles, C names, atomic folders, banners, Jinja2 environment, the document writer",
    ),
    Layer("ccode", ("runtime.ccode.*",), ("base",), "C from CasADi Functions, the compiler"),
    Layer(
        "model",
        ("runtime.model.*",),
        ("base", "ccode"),
        "which model a name means, its generated functions loaded once, its facts",
    ),
    Layer(
        "control",
        ("runtime.control.*",),
        ("base", "ccode", "model"),
        "the control law of eq. 16-21, the fuzzy compensator of eq. 9-13, the leader",
    ),
    Layer(
        "scenario",
        ("runtime.scenario.*",),
        ("base", "ccode", "model", "control"),
        "scenarios as data: robots, controller, disturbances, imperfections, plant options",
    ),
    Layer(
        "team",
        ("runtime.team.*",),
        ("base", "ccode", "model", "control", "scenario"),
        "the team's layout, step, plant (eq. 3), stop checks and log",
    ),
    Layer("fsmc", ("runtime.fsmc.*",), _CORE, "the controller's C"),
    Layer(
        "sim",
        ("runtime.sim.*", "runtime.pil.*"),
        (*_CORE, "fsmc"),
        "the run plan, the runner and its backends (python, c, pil), the plant seam",
    ),
    Layer(
        "results",
        ("runtime.results.*", "runtime.bag.*"),
        (*_CORE, "fsmc", "sim"),
        "runs written to disk: logs, metrics, figures, animations, ROS 2 bags",
    ),
    Layer(
        "report",
        ("runtime.report.*",),
        (*_CORE, "fsmc", "sim", "results"),
        "formation reproduce: the paper's scenarios beside its claims, the sections beyond it",
    ),
    Layer(
        "export",
        ("runtime.export.*",),
        (*_CORE, "fsmc", "sim"),
        "formation export-c, export-py, export-robotarium, compare-run, export-fmu "
        "(runtime.export.fmu)",
    ),
    Layer(
        "campaign",
        ("runtime.campaign.*",),
        (*_CORE, "fsmc", "sim", "results"),
        "formation campaign: Monte Carlo runs over grids on Dask, Parquet, summary, report",
    ),
    Layer(
        "api",
        ("runtime.api",),
        (*_CORE, "fsmc", "sim", "results", "report", "export", "campaign"),
        "the Python API of the runtime: runtime.api",
    ),
    Layer("derive", ("derive.*",), ("base", "ccode"), "the SymPy derivation and generation"),
    Layer(
        "cli",
        ("runtime.cli.*",),
        (*_CORE, "fsmc", "sim", "results", "report", "export", "campaign", "api", "derive"),
        "the formation command: the one composition point",
    ),
)

#: third-party packages -> the layers that may import them (every other layer may not).
RESTRICTED: dict[str, tuple[str, ...]] = {
    "sympy": ("derive", "cli"),
    "dask": ("campaign",),
    "distributed": ("campaign",),
    "pyarrow": ("campaign",),
    "rosbags": ("results",),
    "fmpy": ("export",),
}

#: third-party packages -> the only modules that may import them.
ONLY_IN: dict[str, tuple[str, ...]] = {
    "jinja2": ("runtime.base.templating",),
    "mujoco": ("runtime.sim.plants.mujoco",),
}

#: the top-level packages of the project.
PROJECT = ("derive", "runtime")

"""The import-layer contract of derive/ and runtime/, as data (docs/ARCHITECTURE.md).

Each layer names its modules (dotted patterns: ``runtime.ccode.*`` is that package and
everything in it, ``runtime.*`` every module of ``runtime`` that no more specific pattern
claims) and the layers it may import; a module may always import modules of its own
layer. ``tests/tool/test_architecture.py`` checks every module of the tree against it.

The runtime layers stack as base < ccode < core < fsmc < backends < results, export;
the api (``runtime.api``) sits on all of them; derive sits beside them on
base and ccode only; cli, the one composition point, sits on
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


LAYERS: tuple[Layer, ...] = (
    Layer(
        "base",
        ("runtime", "runtime.base.*"),
        (),
        "the runtime package (imports nothing: every module runs it first); errors, paths, "
        "angles, C names, atomic folders, banners, Jinja2 environment",
    ),
    Layer("ccode", ("runtime.ccode.*",), ("base",), "C from CasADi Functions, the compiler"),
    Layer(
        "core",
        ("runtime.*", "runtime.sim.plants.options"),
        ("base", "ccode"),
        "the paper's runtime: model functions, fuzzy, sliding mode, leader, plant, step",
    ),
    Layer("fsmc", ("runtime.fsmc.*",), ("base", "ccode", "core"), "the controller's C"),
    Layer(
        "backends",
        ("runtime.c_backend", "runtime.simulate", "runtime.pil.*", "runtime.sim.*"),
        ("base", "ccode", "core", "fsmc"),
        "the run plan, the runner and its backends (python, c, pil), the plant seam",
    ),
    Layer(
        "results",
        (
            "runtime.results",
            "runtime.reproduce",
            "runtime.reproduce_report",
            "runtime.long_horizon",
            "runtime.feedforward_report",
            "runtime.beyond_paper",
            "runtime.physics_report",
            "runtime.bag.*",
        ),
        ("base", "ccode", "core", "fsmc", "backends"),
        "runs written to disk: logs, metrics, figures, the reproduction and its report, ROS 2 bags",
    ),
    Layer(
        "export",
        ("runtime.export.*",),
        ("base", "ccode", "core", "fsmc", "backends"),
        "formation export-c, export-py, export-robotarium, compare-run, export-fmu "
        "(runtime.export.fmu)",
    ),
    Layer(
        "campaign",
        ("runtime.campaign.*",),
        ("base", "ccode", "core", "fsmc", "backends"),
        "formation campaign: Monte Carlo runs over grids on Dask, Parquet, summary, report",
    ),
    Layer(
        "api",
        ("runtime.api",),
        ("base", "ccode", "core", "fsmc", "backends", "results", "export", "campaign"),
        "the Python API of the runtime: runtime.api",
    ),
    Layer("derive", ("derive.*",), ("base", "ccode"), "the SymPy derivation and generation"),
    Layer(
        "cli",
        ("runtime.cli.*",),
        (
            "base",
            "ccode",
            "core",
            "fsmc",
            "backends",
            "results",
            "export",
            "campaign",
            "api",
            "derive",
        ),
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

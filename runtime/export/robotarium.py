"""``formation export-robotarium``: a scenario as an experiment folder for the Robotarium.

The folder holds ``main.py`` (``templates/robotarium/main.py.jinja``, against the
Robotarium's ``rps`` API), the controller module of the scenario's first-order model
(:func:`runtime.export.py_export.numpy_module_source`: the law K1-K3 of docs/kinematic.md
with the scenario's gains), ``formation_loop.py`` (a copy of
:mod:`runtime.export.robotarium_loop`: the limits, the command filter, the record) and a
README; it needs only numpy, scipy, matplotlib, cvxopt and rps. A scenario outside the
testbed's limits is refused (:func:`runtime.export.robotarium_fit.robotarium_setup`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from runtime.base.banner import banner, comment_text, template_label
from runtime.base.owned_dir import owned_dir
from runtime.base.templating import render
from runtime.export import robotarium_loop
from runtime.export.py_export import module_name, numpy_module_source
from runtime.export.robotarium_fit import RobotariumSetup, robotarium_setup
from runtime.fsmc.defaults import controller_defaults
from runtime.model.functions import SchemeFunctions, load_scheme_functions
from runtime.model.reference import resolve_model
from runtime.scenario.spec import Scenario, load_scenario

MAIN_TEMPLATE = "robotarium/main.py.jinja"
README_TEMPLATE = "robotarium/README.md.jinja"


@dataclass(frozen=True)
class RobotariumExport:
    """What :func:`export_robotarium` wrote."""

    out_dir: Path
    scenario: str
    model: str
    files: tuple[str, ...]
    steps: int
    barriers: bool


def robotarium_inputs(scenario: str | Path | Scenario) -> tuple[RobotariumSetup, SchemeFunctions]:
    """The scenario's experiment setup and model, or the refusal naming the limit."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    funcs = load_scheme_functions(resolve_model(sc.model))
    return robotarium_setup(sc, order=funcs.order), funcs


def _list(a: Any) -> str:
    return repr([[float(v) for v in row] for row in a])


def export_robotarium(
    scenario: str | Path | Scenario,
    out_dir: Path,
    *,
    barriers: bool = False,
    command: str = "formation export-robotarium",
    force: bool = False,
) -> RobotariumExport:
    """Write the experiment of ``scenario`` into ``out_dir`` (an owned folder, replaced as a
    whole); ``barriers`` turns the barrier certificates on by default."""
    setup, funcs = robotarium_inputs(scenario)
    sc = setup.scenario
    defaults = controller_defaults(dataclasses.replace(sc, model=sc.model))
    module = module_name(funcs.name)
    source = f"scenario {sc.name}"
    controller = numpy_module_source(funcs, defaults, source=source, command=command)
    main = render(
        MAIN_TEMPLATE,
        banner=banner(
            "hash", source, f"{comment_text(command, 'hash')}: {template_label(MAIN_TEMPLATE)}"
        ),
        scenario_text=_docstring_safe(sc.name),
        model_text=_docstring_safe(funcs.name),
        scenario_repr=repr(sc.name),
        model_repr=repr(funcs.name),
        module=module,
        n_robots=setup.n_robots,
        steps=setup.steps,
        poses=_list(setup.poses),
        leader_v=repr(setup.leader_v),
        leader_w=repr(setup.leader_w),
        leaders=repr(list(setup.leaders)),
        desired=_list(setup.desired),
        barriers=repr(bool(barriers)),
    )
    readme = render(
        README_TEMPLATE,
        banner=banner("markdown", source, template_label(README_TEMPLATE)),
        scenario=sc.name,
        model=funcs.name,
        module=module,
        n_robots=setup.n_robots,
        steps=setup.steps,
        seconds=f"{setup.steps * robotarium_loop.TIME_STEP:.1f}",
        barriers=barriers,
        command=command,
    )
    loop_text = Path(robotarium_loop.__file__).read_text(encoding="utf-8")
    files = {
        "main.py": main,
        f"{module}.py": controller,
        "formation_loop.py": loop_text,
        "README.md": readme,
    }
    with owned_dir(Path(out_dir), command=command, force=force) as tmp:
        for name, text in files.items():
            with open(tmp / name, "w", encoding="utf-8", newline="\n") as handle:
                handle.write(text)
    return RobotariumExport(Path(out_dir), sc.name, funcs.name, tuple(files), setup.steps, barriers)


def _docstring_safe(text: str) -> str:
    return comment_text(text, "hash").replace("\\", "/").replace('"', "'")

"""The generated functions of a model, loaded from its folder's ``casadi/``.

The runtime's only source of the formation dynamics: the relative state (eq. 4-6),
G^{-1} (Remark 4), the uncertainty d (eq. 8) and the plant (eq. 1 or 3) all come from the
files ``formation generate`` wrote; nothing is re-derived here. Which folder is
:mod:`runtime.model.reference`'s to say (a shipped name, a model file, a generated folder);
:mod:`runtime.model.loader` loads each once per process.

:func:`load_scheme_functions` loads every model ``formation generate`` writes and says
what it is:

- ``scheme`` ``"l-psi"`` (one reference robot, outputs ``[l, psi]``) or ``"l-l"`` (two,
  outputs ``[l_ik, l_jk]``), told by the outputs of ``relative_state``;
- ``order`` 2 (accelerations in, eq. 3: ``robot_dynamics``, relative state and rates) or
  1 (velocities in, eq. 1: ``robot_kinematics``, relative state from poses only).

Every generated function takes, per reference robot then for the follower, the pose and
(order 2) the rates, then the inputs, ``Delta`` and ``pi`` in the same order, then ``r``.
:class:`ModelFunctions` is the view of an l-psi model of order 2 (the paper's), whose
functions the paper's controller and the export take by name.
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from runtime.base.errors import FormationError
from runtime.base.paths import display_path
from runtime.model.reference import ModelRef, resolve_model

#: The functions of an l-psi model of order 2, with the output names the simulator needs.
REQUIRED: dict[str, tuple[str, ...]] = {
    "relative_state": ("l", "psi", "dl", "dpsi", "phi"),
    "G_inv": ("G_inv",),
    "uncertainty_d": ("d",),
    "robot_dynamics": ("qdot", "ddq"),
}


@dataclass(frozen=True)
class ModelFunctions:
    """CasADi Functions of one generated l-psi model of order 2."""

    name: str
    relative_state: ca.Function
    G_inv: ca.Function
    uncertainty_d: ca.Function
    robot_dynamics: ca.Function


#: ``relative_state`` outputs of each (scheme, order).
RELATIVE_OUTPUTS: dict[tuple[str, int], tuple[str, ...]] = {
    ("l-psi", 2): ("l", "psi", "dl", "dpsi", "phi"),
    ("l-psi", 1): ("l", "psi", "phi"),
    ("l-l", 2): ("l_ik", "l_jk", "dl_ik", "dl_jk"),
    ("l-l", 1): ("l_ik", "l_jk"),
}
#: The plant function of each order and its outputs.
PLANTS: dict[int, tuple[str, tuple[str, ...]]] = {
    2: ("robot_dynamics", ("qdot", "ddq")),
    1: ("robot_kinematics", ("qdot",)),
}


@dataclass(frozen=True)
class SchemeFunctions:
    """CasADi Functions of one generated model, with its scheme and order."""

    name: str
    scheme: str
    order: int
    relative_state: ca.Function
    G_inv: ca.Function
    uncertainty_d: ca.Function
    plant: ca.Function  # robot_dynamics (order 2) or robot_kinematics (order 1)

    @property
    def n_references(self) -> int:
        """Reference robots per follower: 1 (l-psi) or 2 (l-l)."""
        return 1 if self.scheme == "l-psi" else 2


def as_scheme_functions(funcs: ModelFunctions | SchemeFunctions) -> SchemeFunctions:
    """``funcs`` as :class:`SchemeFunctions` (an l-psi model of order 2 given as its
    :class:`ModelFunctions` view: the same Functions)."""
    if isinstance(funcs, SchemeFunctions):
        return funcs
    f = funcs
    return SchemeFunctions(
        f.name, "l-psi", 2, f.relative_state, f.G_inv, f.uncertainty_d, f.robot_dynamics
    )


def _load(folder: Path, model: str, name: str) -> ca.Function:
    path = folder / f"{name}.casadi"
    if not path.is_file():
        raise FormationError(f"model {model!r}: {display_path(path)} missing")
    try:
        return ca.Function.load(str(path))
    except RuntimeError as exc:
        raise FormationError(f"{path}: not a loadable CasADi function ({exc})") from None


def load_scheme_functions(
    model: str | Path | ModelRef, root: Path | None = None
) -> SchemeFunctions:
    """Load the model's ``casadi/`` (``model``: anything
    :func:`runtime.model.reference.resolve_model` takes; with ``root``, ``<root>/<model>/``) and
    tell its scheme and order; one clear error when missing or of no known kind."""
    if root is None:
        ref = resolve_model(model)
        folder, name, label = ref.casadi_dir, ref.name, ref.label
    else:
        folder, name = Path(root) / str(model) / "casadi", str(model)
        label = name
    if not folder.is_dir():
        raise FormationError(
            f"no generated functions for model {label!r} ({display_path(folder)} missing): "
            f"run `{shlex.join(['formation', 'generate', '--model', str(label)])}`"
        )
    order = 1 if (folder / "robot_kinematics.casadi").is_file() else 2
    rel = _load(folder, label, "relative_state")
    outputs = tuple(rel.name_out())
    kinds = [k for k, v in RELATIVE_OUTPUTS.items() if v == outputs and k[1] == order]
    if not kinds:
        raise FormationError(
            f"model {label!r}: relative_state has outputs {list(outputs)}, which is no "
            "scheme the simulator knows (l-psi or l-l, order 1 or 2)"
        )
    plant_name, plant_outputs = PLANTS[order]
    plant = _load(folder, label, plant_name)
    if tuple(plant.name_out()) != plant_outputs:
        raise FormationError(
            f"model {label!r}: {plant_name} has outputs {plant.name_out()}, the simulator "
            f"needs {list(plant_outputs)}"
        )
    return SchemeFunctions(
        name=name,
        scheme=kinds[0][0],
        order=order,
        relative_state=rel,
        G_inv=_load(folder, label, "G_inv"),
        uncertainty_d=_load(folder, label, "uncertainty_d"),
        plant=plant,
    )


def load_model_functions(model: str | Path | ModelRef, root: Path | None = None) -> ModelFunctions:
    """The functions of an l-psi model of order 2 (``model`` and ``root`` as
    :func:`load_scheme_functions` takes them); a clear error when the model is of another
    kind or a function has other outputs than :data:`REQUIRED`."""
    funcs = load_scheme_functions(model, root)
    what = f"model {funcs.name!r}"
    if (funcs.scheme, funcs.order) != ("l-psi", 2):
        raise FormationError(
            f"{what} is {funcs.scheme} of order {funcs.order}; the simulator needs an l-psi "
            "model of order 2 here (relative_state, G_inv, uncertainty_d, robot_dynamics)"
        )
    loaded = {
        "relative_state": funcs.relative_state,
        "G_inv": funcs.G_inv,
        "uncertainty_d": funcs.uncertainty_d,
        "robot_dynamics": funcs.plant,
    }
    for name, outputs in REQUIRED.items():
        if tuple(loaded[name].name_out()) != outputs:
            raise FormationError(
                f"{what}: {name} has outputs {loaded[name].name_out()}, the simulator needs "
                f"{list(outputs)} (l-psi scheme, order 2)"
            )
    return ModelFunctions(name=funcs.name, **loaded)

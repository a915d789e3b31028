"""The generated functions of a model, loaded from its folder's ``casadi/``.

The runtime's only source of the formation dynamics: the relative state
(eq. 4-6), G^{-1} (Remark 4), the uncertainty d (eq. 8) and the plant (eq. 3)
all come from the files ``formation generate`` wrote; nothing is re-derived here.
Which folder is :mod:`runtime.model_ref`'s to say (a shipped name, a model file, a
generated folder).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from runtime.base.errors import FormationError
from runtime.base.paths import display_path
from runtime.model_ref import ModelRef, resolve_model

#: The functions the simulator needs, with the output names it relies on.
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


def load_model_functions(model: str | Path | ModelRef, root: Path | None = None) -> ModelFunctions:
    """Load the model's ``casadi/*.casadi`` (``model``: a shipped name, a model file whose
    cache entry exists, a generated folder or a resolved :class:`~runtime.model_ref.ModelRef`;
    ``root``: a folder holding ``<model>/`` instead); a clear error when missing or
    unsuitable."""
    if root is not None:
        ref = ModelRef(str(model), Path(root) / str(model), "folder")
    else:
        ref = resolve_model(model)
    folder = ref.casadi_dir
    what = f"model {ref.label!r}"
    if not folder.is_dir():
        raise FormationError(f"{what}: no generated functions ({display_path(folder)} missing)")
    loaded: dict[str, ca.Function] = {}
    for name, outputs in REQUIRED.items():
        path = folder / f"{name}.casadi"
        if not path.is_file():
            raise FormationError(
                f"{what}: {display_path(path)} missing; the simulator needs an l-psi model of "
                "order 2 (relative_state, G_inv, uncertainty_d, robot_dynamics)"
            )
        try:
            fn = ca.Function.load(str(path))
        except RuntimeError as exc:
            raise FormationError(f"{path}: not a loadable CasADi function ({exc})") from None
        if tuple(fn.name_out()) != outputs:
            raise FormationError(
                f"{what}: {name} has outputs {fn.name_out()}, the simulator needs "
                f"{list(outputs)} (l-psi scheme, order 2)"
            )
        loaded[name] = fn
    return ModelFunctions(name=ref.name, **loaded)

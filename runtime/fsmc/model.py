"""The model functions the controller calls, for every scheme and order: ``relative_state``
(eq. 4-6, or the l-l scheme's distances), ``G_inv`` (eq. 7) and the nominal ``d_0`` of
eq. (8) (``ra-smc-ff``: :func:`runtime.control.law.nominal_d_of`).

:func:`load_controller_model` takes them from the model's loaded functions
(:func:`runtime.model.loader.load_model`: ``generated/<model>/casadi/*.casadi``);
:func:`controller_model` builds them from functions already loaded. The C of
``fsmc_step`` takes the reference robots' states one after the other in ``leader[]``
(``FSMC_N_REFS`` of them: 1 for l-psi, 2 for l-l) and, at order 1, poses only
(``FSMC_STATE_SIZE = 3``); :func:`scheme_of` says which. They are evaluated in Python by
:func:`~runtime.export.reference.fsmc_reference_step`, and exported as C.

Model C. CasADi's C of the three functions the controller needs is regenerated,
for either real type, from ``generated/<model>/casadi/*.casadi`` through the
project's generator (:func:`runtime.ccode.casadi_c.casadi_c_sources`: CasADi's
CodeGenerator, then :func:`runtime.ccode.c_polish.polish`, which makes the
float build compute in float). Its symbols carry the prefix ``fsmc_<model>_casadi``
so the export links next to ``generated/<model>/c``. It compiles clean with
``-Wconversion -Wdouble-promotion`` as it is;
:func:`~runtime.ccode.c_polish.check_float_only` proves the float sources use no
double.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from runtime.base.banner import banner
from runtime.base.errors import FormationError
from runtime.base.names import c_identifier
from runtime.ccode.casadi_c import CASADI_VERSION, casadi_c_sources
from runtime.ccode.context import ModelNames
from runtime.control.law import nominal_d_of
from runtime.model.facts import castor_offset_of
from runtime.model.functions import ModelFunctions, SchemeFunctions, as_scheme_functions
from runtime.model.loader import load_model
from runtime.model.reference import ModelRef

#: The C functions of the model, in the order of the export's CasADi C.
MODEL_FUNCTIONS = ("relative_state", "G_inv", "nominal_d")
#: Outputs of ``relative_state`` the controller uses, in the order of ``rel[]``.
REL_OUTPUTS = ("l", "psi", "dl", "dpsi")


class ExportNames(ModelNames):
    """C names of the export's copy of CasADi's code: ``fsmc_<model>_casadi``."""

    @property
    def casadi_base(self) -> str:
        return f"fsmc_{c_identifier(self.model)}_casadi"


@dataclass(frozen=True)
class ControllerScheme:
    """The scheme and order of a controller model, told by its ``relative_state``."""

    ll: bool
    order: int

    @property
    def extended(self) -> bool:
        """Anything but the paper's l-psi scheme of order 2."""
        return self.ll or self.order == 1

    @property
    def n_refs(self) -> int:
        """The reference robots whose states ``leader[]`` holds: 2 for l-l, else 1."""
        return 2 if self.ll else 1

    @property
    def state_size(self) -> int:
        """Entries of a robot's state in the C: a pose (order 1) or pose and rates."""
        return 6 if self.order == 2 else 3


def scheme_of(relative_state: ca.Function) -> ControllerScheme:
    """The scheme (l-l when the outputs are ``l_ik, l_jk, ...``) and order (1 when the
    follower's rates ``dq_k`` are no input) of a generated ``relative_state``."""
    return ControllerScheme(
        ll="l_ik" in relative_state.name_out(),
        order=2 if "dq_k" in relative_state.name_in() else 1,
    )


@dataclass(frozen=True)
class ControllerModel:
    """The model functions the controller calls: ``relative_state`` and ``G_inv`` as
    generated, and ``nominal_d`` (eq. 8 at Delta = 0, pi = 0,
    :func:`runtime.control.law.nominal_d_of`); ``functions`` the whole loaded model."""

    model: str
    relative_state: ca.Function
    G_inv: ca.Function
    nominal_d: ca.Function
    functions: SchemeFunctions

    @property
    def scheme(self) -> ControllerScheme:
        """The scheme and order of the model (:func:`scheme_of`)."""
        return scheme_of(self.relative_state)

    def relative(self, leader: np.ndarray, follower: np.ndarray, r: float) -> np.ndarray:
        """The relative state of ``follower`` to the reference robots ``leader`` (their
        states one after the other, as ``fsmc_step`` takes them): ``[l, psi, dl, dpsi]``
        (eq. 4-6; ``[l_ik, l_jk, ...]`` for l-l), the rates left out at order 1."""
        out = self.relative_state(*_model_args(self.relative_state, leader, follower, r))
        return np.array([float(v) for v in out[: 4 if self.scheme.order == 2 else 2]])

    def castor_offset(self, r: float) -> float | None:
        """The distance from the follower's centre to its measured point (eq. 4) for the
        radius ``r`` (:func:`runtime.model.facts.castor_offset_of`), to 12 digits; None
        when the offset is the radius itself (the paper's castor on the rim)."""
        return castor_offset_of(self.relative_state, r)

    def g_inv(self, leader: np.ndarray, follower: np.ndarray, r: float) -> np.ndarray:
        """``G^{-1}`` (2 x 2) of eq. (7)."""
        out = self.G_inv(*_model_args(self.G_inv, leader, follower, r))
        return np.array(out if not isinstance(out, list | tuple) else out[0], dtype=float)


def _model_args(f: ca.Function, leader: np.ndarray, follower: np.ndarray, r: float) -> list:
    """The generated function's arguments (by input name) from ``fsmc_step``'s arrays:
    the reference robots' states one after the other, the follower's state, ``r``."""
    leader = np.asarray(leader, dtype=float).ravel()
    follower = np.asarray(follower, dtype=float).ravel()
    size = follower.size
    slots = {
        "q_i": leader[0:3],
        "dq_i": leader[3:6],
        "q_j": leader[size : size + 3],
        "dq_j": leader[size + 3 : size + 6],
        "q_k": follower[0:3],
        "dq_k": follower[3:6],
        "r": np.array([r]),
    }
    return [slots[f.name_in(i)] for i in range(f.n_in())]


def controller_model(loaded: SchemeFunctions | ModelFunctions) -> ControllerModel:
    """The controller's functions of a loaded model (any scheme and order), checked: one
    2 x 2 ``G_inv`` and one 2-vector ``uncertainty_d``."""
    funcs = as_scheme_functions(loaded)
    what = f"model {funcs.name!r}"
    g, d = funcs.G_inv, funcs.uncertainty_d
    if g.n_out() != 1 or g.size_out(0) != (2, 2):
        raise FormationError(f"{what}: G_inv must give one 2 x 2 matrix")
    if d.n_out() != 1 or d.size_out(0) != (2, 1):
        raise FormationError(f"{what}: uncertainty_d must give one 2-vector")
    return ControllerModel(funcs.name, funcs.relative_state, g, nominal_d_of(funcs), funcs)


def load_controller_model(
    model: str | Path | ModelRef, *, any_scheme: bool = False
) -> ControllerModel:
    """The controller's functions of the model (``model``: anything
    :func:`runtime.model.reference.resolve_model` takes, loaded once per process by
    :func:`runtime.model.loader.load_model`). Without ``any_scheme`` the model must be of
    the paper's l-psi scheme of order 2 (the firmware's and the paper's export); with it,
    any generated scheme and order."""
    funcs = load_model(model).functions
    if not any_scheme and (funcs.scheme, funcs.order) != ("l-psi", 2):
        raise FormationError(
            f"model {funcs.name!r} is {funcs.scheme} of order {funcs.order}: this needs the "
            "l-psi scheme of order 2"
        )
    return controller_model(funcs)


def model_c_sources(fns: ControllerModel, real: str, source: str) -> dict[str, str]:
    """CasADi's C (file name -> text) of ``relative_state``, ``G_inv`` and ``nominal_d``
    for ``real``."""
    names = ExportNames(fns.model)
    tool = f"casadi.CodeGenerator {CASADI_VERSION} and runtime/ccode/c_polish.py"
    return casadi_c_sources(
        {"relative_state": fns.relative_state, "G_inv": fns.G_inv, "nominal_d": fns.nominal_d},
        list(MODEL_FUNCTIONS),
        names,
        real=real,
        banner=banner("c", source, tool),
    )


def model_c_sources_names(fns: ControllerModel) -> tuple[str, str]:
    """The file names of :func:`model_c_sources`."""
    base = ExportNames(fns.model).casadi_base
    return f"{base}.c", f"{base}.h"

"""The model functions the controller calls: ``relative_state`` (eq. 4-6), ``G_inv`` (eq. 7)
and the nominal ``d_0 = L u_i + F`` of eq. (8) (``ra-smc-ff``).

``relative_state`` and ``G_inv`` are loaded from ``generated/<model>/casadi/*.casadi``
with their signatures checked (the l-psi scheme of order 2); ``nominal_d`` is
:func:`runtime.control.sliding_mode.nominal_d_function` of the generated ``uncertainty_d``.
They are evaluated in Python by :func:`~runtime.export.reference.fsmc_reference_step`,
and exported as C. Not through :mod:`runtime.model.functions`: that loader needs the
simulator's functions (``robot_dynamics`` too) with exact output names and words its
errors for the simulator; the export needs these three only.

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

import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from runtime.base.banner import banner
from runtime.base.errors import FormationError
from runtime.base.names import c_identifier
from runtime.base.paths import display_path
from runtime.ccode.casadi_c import CASADI_VERSION, casadi_c_sources
from runtime.ccode.context import ModelNames
from runtime.control.sliding_mode import nominal_d_function
from runtime.model.functions import SchemeFunctions
from runtime.model.reference import ModelRef, resolve_model

#: Inputs of ``relative_state`` and ``G_inv``, in order: name -> length.
MODEL_INPUTS = (("q_i", 3), ("dq_i", 3), ("q_k", 3), ("dq_k", 3), ("r", 1))
#: How far ahead [m] :meth:`ControllerModel.castor_offset` puts the leader: beyond any
#: castor offset a model file allows (derive/model_file.py MAX_CASTOR_OFFSET = 10 m).
PROBE = 100.0
#: Inputs of ``uncertainty_d`` (eq. 8), in order: name -> length.
D_INPUTS = (
    *MODEL_INPUTS[:4],
    ("u_i", 2),
    ("u_k", 2),
    ("Delta_i", 2),
    ("Delta_k", 2),
    ("pi_i", 3),
    ("pi_k", 3),
    ("r", 1),
)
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
class ControllerModel:
    """The model functions the controller calls: two generated ones, loaded from
    ``generated/<model>/``, and ``nominal_d`` (eq. 8 at Delta = 0, pi = 0) built from a
    third (:func:`runtime.control.sliding_mode.nominal_d_function`). ``scheme_functions`` is the
    whole model for the l-l scheme and first-order models
    (:func:`runtime.fsmc.scheme_model.load_scheme_controller_model`), None for the paper's."""

    model: str
    relative_state: ca.Function
    G_inv: ca.Function
    nominal_d: ca.Function
    scheme_functions: SchemeFunctions | None = None

    def relative(self, leader: np.ndarray, follower: np.ndarray, r: float) -> np.ndarray:
        """``[l, psi, dl, dpsi]`` (eq. 4-6) of states ``[x, y, theta, xdot, ydot, thetadot]``."""
        out = self.relative_state(*_model_args(leader, follower, r))
        names = [self.relative_state.name_out(i) for i in range(self.relative_state.n_out())]
        return np.array([float(out[names.index(n)]) for n in REL_OUTPUTS])

    def castor_offset(self, r: float) -> float | None:
        """The distance from the follower's centre to its measured point (eq. 4) for the
        radius ``r``, read off ``relative_state`` (leader :data:`PROBE` m ahead of a follower
        at the origin heading along x, at rest: ``l = PROBE - offset``), to 12 digits; None
        when the offset is the radius itself (the paper's castor on the rim)."""
        leader = np.array([PROBE, 0.0, 0.0, 0.0, 0.0, 0.0])
        offsets = [
            round(PROBE - float(self.relative(leader, np.zeros(6), radius)[0]), 12)
            for radius in (r, 2.0 * r)
        ]
        if math.isclose(offsets[0], r, abs_tol=1e-12) and math.isclose(
            offsets[1], 2.0 * r, abs_tol=1e-12
        ):
            return None
        return offsets[0]

    def g_inv(self, leader: np.ndarray, follower: np.ndarray, r: float) -> np.ndarray:
        """``G^{-1}`` (2 x 2) of eq. (7)."""
        out = self.G_inv(*_model_args(leader, follower, r))
        return np.array(out if not isinstance(out, list | tuple) else out[0], dtype=float)


def _model_args(leader: np.ndarray, follower: np.ndarray, r: float) -> list[np.ndarray]:
    leader = np.asarray(leader, dtype=float)
    follower = np.asarray(follower, dtype=float)
    return [leader[:3], leader[3:], follower[:3], follower[3:], np.array([r])]


def load_controller_model(model: str | Path | ModelRef) -> ControllerModel:
    """``relative_state``, ``G_inv`` and ``uncertainty_d`` of the model's ``casadi/``
    (``model``: anything :func:`runtime.model.reference.resolve_model` takes), signatures
    checked; ``nominal_d`` built from the last.

    The controller needs the l-psi scheme of order 2: both functions of
    ``(q_i[3], dq_i[3], q_k[3], dq_k[3], r)``, ``relative_state`` giving at least
    ``l, psi, dl, dpsi`` and ``G_inv`` one 2 x 2 matrix. Anything else (the l-l
    scheme, the kinematic model) is a :class:`FormationError` here:
    :func:`runtime.fsmc.scheme_model.load_scheme_controller_model` loads those.
    """
    ref = resolve_model(model)
    folder = ref.casadi_dir
    model = ref.label
    if not folder.is_dir():
        raise FormationError(f"model {model!r}: {display_path(folder)} not found")
    loaded = {}
    for name in ("relative_state", "G_inv", "uncertainty_d"):
        path = folder / f"{name}.casadi"
        if not path.is_file():
            raise FormationError(f"model {model!r}: {display_path(path)} not found")
        loaded[name] = ca.Function.load(str(path))
    for name, f in loaded.items():
        got = [(f.name_in(i), f.size_in(i)) for i in range(f.n_in())]
        inputs = D_INPUTS if name == "uncertainty_d" else MODEL_INPUTS
        if got != [(n, (k, 1)) for n, k in inputs]:
            raise FormationError(
                f"model {model!r} does not fit the follower controller: {name} takes "
                f"{', '.join(n for n, _ in got)}, not {', '.join(n for n, _ in inputs)} "
                "(this loader takes the l-psi scheme of order 2; runtime.fsmc.scheme_model "
                "loads the others)"
            )
    rs = loaded["relative_state"]
    outs = {rs.name_out(i): rs.size_out(i) for i in range(rs.n_out())}
    if any(outs.get(n) != (1, 1) for n in REL_OUTPUTS):
        raise FormationError(
            f"model {model!r} does not fit the follower controller: relative_state gives "
            f"{', '.join(outs)}, not l, psi, dl, dpsi"
        )
    g = loaded["G_inv"]
    if g.n_out() != 1 or g.size_out(0) != (2, 2):
        raise FormationError(f"model {model!r}: G_inv must give one 2 x 2 matrix")
    d = loaded["uncertainty_d"]
    if d.n_out() != 1 or d.size_out(0) != (2, 1):
        raise FormationError(f"model {model!r}: uncertainty_d must give one 2-vector")
    return ControllerModel(ref.name, rs, g, nominal_d_function(d))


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

"""The model functions the controller calls, for the l-l scheme and first-order models.

The counterpart of :func:`runtime.fsmc.model.load_controller_model` (the paper's l-psi
models of order 2) for every other generated model: ``relative_state`` and ``G_inv`` as
generated, and the nominal ``d_0`` of :func:`runtime.control.law.nominal_d_of`
(``ra-smc-ff``). The C of ``fsmc_step`` for these models takes the reference robots'
states one after the other in ``leader[]`` (``FSMC_N_REFS`` of them: 2 for l-l) and, at
order 1, poses only (``FSMC_STATE_SIZE = 3``); :func:`scheme_of` says which.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from runtime.control.law import nominal_d_of
from runtime.fsmc.model import ControllerModel
from runtime.model.facts import castor_offset_of
from runtime.model.loader import load_model
from runtime.model.reference import ModelRef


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
        return 2 if self.ll else 1

    @property
    def state_size(self) -> int:
        return 6 if self.order == 2 else 3


def scheme_of(relative_state: ca.Function) -> ControllerScheme:
    """The scheme (l-l when the outputs are ``l_ik, l_jk, ...``) and order (1 when the
    follower's rates ``dq_k`` are no input) of a generated ``relative_state``."""
    return ControllerScheme(
        ll="l_ik" in relative_state.name_out(),
        order=2 if "dq_k" in relative_state.name_in() else 1,
    )


def load_scheme_controller_model(model: str | Path | ModelRef) -> ControllerModel:
    """``relative_state``, ``G_inv`` and ``nominal_d`` of any generated model (``model``:
    anything :func:`runtime.model.reference.resolve_model` takes), named by the model's own name."""
    funcs = load_model(model).functions
    return ControllerModel(
        funcs.name,
        funcs.relative_state,
        funcs.G_inv,
        nominal_d_of(funcs),
        scheme_functions=funcs,
    )


def scheme_castor_offset(fns: ControllerModel, r: float) -> float | None:
    """The follower's castor offset (eq. 4) for the radius ``r``, read off the first output
    of ``relative_state`` (``l`` or ``l_ik``): reference robot ``i`` :data:`PROBE` m ahead of
    a follower at the origin heading along x, at rest (robot ``j`` of the l-l scheme
    :data:`PROBE` m to the side), so that output is ``PROBE - offset``; to 12 digits, None
    when the offset is the radius itself (the paper's castor on the rim). The counterpart of
    :meth:`runtime.fsmc.model.ControllerModel.castor_offset` for every scheme and order."""
    return castor_offset_of(fns.relative_state, r)

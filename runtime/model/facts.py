"""What a generated model assumes, read off its own functions: the facts every result and
export states about the model it came from.

A generated folder holds the CasADi Functions of one model file (eq. 1-8) and a
``manifest.json`` with the SHA-256 of that file. :func:`model_facts` tells, from the
Functions alone (so the same for a shipped model, a model file's cache entry and a
folder of ``formation generate --out``):

- the scheme and order (:mod:`runtime.model.functions`);
- the castor offset of eq. (4): ``relative_state`` with reference robot ``i``
  :data:`PROBE` m ahead of a follower at rest at the origin heading along x gives
  ``l = PROBE - offset``; evaluated at two radii, an offset that follows the radius is
  the paper's castor on the rim (``"r"``), any other is a number baked into the model;
- the uncertainty structure of eq. (3), from the plant (``robot_dynamics`` or
  ``robot_kinematics``) of one robot at rest heading along x: ``Delta`` acts when an
  input scaled by ``I + Delta`` changes the rates; the disturbance ``pi`` is
  ``"additive"`` when a lateral ``pi_y`` acts, ``"matched"`` when only ``pi_x`` (along
  the heading) and ``pi_theta`` do, ``"none"`` when no component does;
- the lateral damping ``c`` (order 2): the lateral acceleration of a unit lateral speed.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from runtime.model.functions import SchemeFunctions
from runtime.model.loader import load_model
from runtime.model.reference import ModelRef, resolve_model

#: How far ahead [m] the castor probe puts the reference robot: beyond any castor offset a
#: model file allows (derive/model_file.py MAX_CASTOR_OFFSET = 10 m).
PROBE = 100.0
#: A rate change below this is no dependence (the probes' inputs are of order 1).
_ZERO = 1e-12


@dataclass(frozen=True)
class ModelFacts:
    """The assumptions of a generated model and where it came from (module docstring)."""

    name: str
    label: str
    source_sha256: str | None
    scheme: str
    order: int
    castor_offset: float | None  # None: the robot radius r (the paper's castor on the rim)
    parameter_variation: bool
    disturbance: str  # "additive" | "matched" | "none"
    lateral_damping: float

    @property
    def castor_text(self) -> str:
        """``r`` (the radius, run-time configuration) or the offset in metres."""
        return "r" if self.castor_offset is None else f"{self.castor_offset:g} m"

    @property
    def short_hash(self) -> str:
        """The first 12 hex digits of the model file's SHA-256 (``?`` when not recorded)."""
        return (self.source_sha256 or "?")[:12]

    @property
    def title(self) -> str:
        """``model NAME (sha256 HASH)``: how a figure or a summary names the model."""
        return f"model {self.name} (sha256 {self.short_hash})"

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "given_as": self.label,
            "source_sha256": self.source_sha256,
            "scheme": self.scheme,
            "order": self.order,
            "castor_offset": "r" if self.castor_offset is None else self.castor_offset,
            "parameter_variation": self.parameter_variation,
            "disturbance": self.disturbance,
            "lateral_damping": self.lateral_damping,
        }


def castor_offset_of(relative_state: ca.Function, r: float) -> float | None:
    """The follower's castor offset (eq. 4) for the radius ``r``, to 12 digits; None when
    it is the radius itself (module docstring). Robot ``j`` of the l-l scheme sits
    :data:`PROBE` m to the side; the first output is ``l`` or ``l_ik``."""
    slots = {
        "q_i": [PROBE, 0.0, 0.0],
        "q_j": [0.0, PROBE, 0.0],
        "q_k": [0.0, 0.0, 0.0],
        "dq_i": [0.0] * 3,
        "dq_j": [0.0] * 3,
        "dq_k": [0.0] * 3,
    }
    offsets = []
    for radius in (r, 2.0 * r):
        args = [
            np.array(slots[n]) if n != "r" else np.array([radius]) for n in relative_state.name_in()
        ]
        offsets.append(round(PROBE - float(relative_state(*args)[0]), 12))
    if math.isclose(offsets[0], r, abs_tol=1e-12) and math.isclose(
        offsets[1], 2.0 * r, abs_tol=1e-12
    ):
        return None
    return offsets[0]


def _rates(plant: ca.Function, **given: list[float]) -> np.ndarray:
    """The plant's rate outputs (``ddq``, else ``qdot``) of one robot at rest at the
    origin heading along x, with ``given`` inputs (the others zero)."""
    args = {n: np.array(given.get(n, [0.0] * plant.size1_in(n))) for n in plant.name_in()}
    out = plant.call(args)
    return np.array(out["ddq" if "ddq" in out else "qdot"], dtype=float).ravel()


def _acts(plant: ca.Function, base: dict, **change: list[float]) -> bool:
    return bool(np.max(np.abs(_rates(plant, **base, **change) - _rates(plant, **base))) > _ZERO)


def facts_of(funcs: SchemeFunctions, label: str, source_sha256: str | None, r: float) -> ModelFacts:
    """The :class:`ModelFacts` of loaded functions (module docstring); ``r`` the radius."""
    plant = funcs.plant
    u = {"u": [1.0, 1.0]}
    variation = _acts(plant, u, Delta=[0.1, 0.1])
    if _acts(plant, {}, pi=[0.0, 1.0, 0.0]):
        disturbance = "additive"
    elif _acts(plant, {}, pi=[1.0, 0.0, 0.0]) or _acts(plant, {}, pi=[0.0, 0.0, 1.0]):
        disturbance = "matched"
    else:
        disturbance = "none"
    damping = 0.0
    if funcs.order == 2:
        damping = round(-float(_rates(plant, dq=[0.0, 1.0, 0.0])[1]), 12) + 0.0
    return ModelFacts(
        name=funcs.name,
        label=label,
        source_sha256=source_sha256,
        scheme=funcs.scheme,
        order=funcs.order,
        castor_offset=castor_offset_of(funcs.relative_state, r),
        parameter_variation=variation,
        disturbance=disturbance,
        lateral_damping=damping,
    )


def source_sha256(folder: Path) -> str | None:
    """The model file's SHA-256 that ``<folder>/manifest.json`` records, if any."""
    try:
        manifest = json.loads((folder / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    model = manifest.get("model") if isinstance(manifest, dict) else None
    sha = model.get("source_sha256") if isinstance(model, dict) else None
    return sha if isinstance(sha, str) else None


def model_facts(model: str | Path | ModelRef, r: float = 0.05) -> ModelFacts:
    """The :class:`ModelFacts` of a model (anything :func:`runtime.model.reference.resolve_model`
    takes; a model file must have its cache entry); ``r`` the robot radius the castor
    probe uses (any value > 0: the verdict ``r`` or a number does not depend on it)."""
    ref = model if isinstance(model, ModelRef) else resolve_model(model)
    return facts_of(load_model(ref).functions, ref.label, source_sha256(ref.folder), r)


__all__ = ["PROBE", "ModelFacts", "castor_offset_of", "facts_of", "model_facts"]

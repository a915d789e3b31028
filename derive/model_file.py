"""Model files: the modelling assumptions of the derivation, as data (TOML).

A model file is never executed: it is read and validated into :class:`ModelSpec`
through :mod:`runtime.base.config`; a bad value names the key, the file and what
is allowed. Keys (README, "Model files"):

- ``name``: the model's name, used for ``generated/<name>/``;
- ``scheme``: ``"l-psi"`` (the paper, eq. 4-6) or ``"l-l"`` (follower keeps
  its distances to two robots, Desai's l-l scheme);
- ``order``: 2 (accelerations as inputs, eq. 3) or 1 (velocities, eq. 1);
- ``[robot] castor_offset``: ``"r"`` (the paper: the measured point is the
  front castor on the rim, eq. 4) or a number of metres in
  ``[0, MAX_CASTOR_OFFSET]``;
- ``[robot] lateral_damping``: a viscous acceleration ``-c v_perp`` across the
  wheels (``c`` in 1/s, ``[0, MAX_LATERAL_DAMPING]``, default 0: the paper's
  model), order 2 only;
- ``[uncertainty] parameter_variation``: the Delta_n term of eq. (3);
- ``[uncertainty] disturbance``: pi_n of eq. (3): ``"additive"`` (the paper: all
  three components added to the accelerations), ``"matched"`` (only the parts
  along the heading and on the rotation, where the inputs act) or ``"none"``.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass
from pathlib import Path

from runtime.base import paths
from runtime.base.config import Table, describe, parse_toml, read_toml
from runtime.base.errors import FormationError
from runtime.base.special_files import regular_file_problem

MODELS_DIR = paths.MODELS_DIR

SCHEMES = ("l-psi", "l-l")
ORDERS = (1, 2)
DISTURBANCES = ("additive", "matched", "none")
#: Largest castor offset [m]: far beyond any wheeled robot, and small enough that
#: the offset's powers in eq. (4)-(7) stay finite in float.
MAX_CASTOR_OFFSET = 10.0
#: Largest lateral damping [1/s]: a time constant of 1 ms across the wheels, stiffer
#: than any tyre and still resolved by the plant's RK4 at the paper's 1 ms step.
MAX_LATERAL_DAMPING = 1000.0
_NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9_-]*\Z")

_TOP_KEYS = ("name", "scheme", "order", "robot", "uncertainty", "description")
_ROBOT_KEYS = ("castor_offset", "lateral_damping")
_UNCERTAINTY_KEYS = ("parameter_variation", "disturbance")


@dataclass(frozen=True)
class ModelSpec:
    """The validated assumptions of one model file.

    ``castor_offset`` is ``None`` for the paper's convention (offset = robot
    radius ``r``, a symbol) or a float in metres; ``lateral_damping`` is the
    viscous coefficient ``c`` [1/s] across the wheels (0: the paper's eq. 3).
    """

    name: str
    scheme: str
    order: int
    castor_offset: float | None
    parameter_variation: bool
    disturbance: str
    description: str
    source: str  # path of the file it came from
    text: str  # the file's exact text (hashed into manifests)
    lateral_damping: float = 0.0

    @property
    def sha256(self) -> str:
        """Content hash of the model file's text."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    @property
    def n_leaders(self) -> int:
        """Robots the follower's outputs refer to: 1 (l-psi) or 2 (l-l)."""
        return 1 if self.scheme == "l-psi" else 2


def resolve_model_path(name_or_path: str) -> Path:
    """A bare name is looked up in ``derive/models/``; anything else is a path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.parent != Path(".") or p.exists():
        if not p.is_file():
            problem = regular_file_problem(p) if os.path.lexists(p) else None
            raise FormationError(f"model file {name_or_path!r} {problem or 'not found'}")
        return p
    candidate = MODELS_DIR / f"{name_or_path}.toml"
    if not candidate.is_file():
        known = ", ".join(sorted(m.stem for m in MODELS_DIR.glob("*.toml")))
        example = name_or_path if name_or_path.isprintable() else "my-model"
        raise FormationError(
            f"unknown model {name_or_path!r} (known models: {known}); a model file of your "
            f"own is given by its path, e.g. --model ./{example}.toml"
        )
    return candidate


def available_models() -> list[str]:
    """Names of the model files shipped in ``derive/models/``, sorted."""
    return sorted(m.stem for m in MODELS_DIR.glob("*.toml"))


def load_model(name_or_path: str) -> ModelSpec:
    """Read and validate a model file (by name or path) into a :class:`ModelSpec`."""
    path = resolve_model_path(name_or_path)
    text, data = read_toml(path)
    return _model(data, text, path)


def parse_model(text: str, path: Path | str = "<string>") -> ModelSpec:
    """Validate the TOML text of a model file; errors name the key and the file."""
    return _model(parse_toml(text, path), text, path)


def _model(data: dict, text: str, path: Path | str) -> ModelSpec:
    top = Table(data, path, allowed=_TOP_KEYS, required=("name", "scheme", "order"))
    name = top.string("name", pattern=_NAME_RE, what="a string of letters, digits, '-' or '_'")
    scheme = top.choice("scheme", SCHEMES)
    order = top.choice("order", ORDERS)
    description = top.string("description", "")
    robot = top.table("robot", allowed=_ROBOT_KEYS)
    castor_offset: float | None = None
    if robot.raw("castor_offset", "r") != "r":
        offset = robot.raw("castor_offset")
        if isinstance(offset, bool) or not isinstance(offset, int | float):
            raise robot.error(
                "castor_offset",
                f'expected "r" (the robot radius, as in the paper) or a number in metres, '
                f"got {describe(offset)}",
            )
        castor_offset = robot.number(
            "castor_offset", at_least=0.0, at_most=MAX_CASTOR_OFFSET, what="a number in metres"
        )
    lateral_damping = robot.number(
        "lateral_damping",
        0.0,
        at_least=0.0,
        at_most=MAX_LATERAL_DAMPING,
        what="a damping coefficient in 1/s",
    )
    if lateral_damping and int(order) != 2:
        raise robot.error("lateral_damping", "acts on accelerations: it needs order = 2 (eq. 3)")
    unc = top.table("uncertainty", allowed=_UNCERTAINTY_KEYS)
    return ModelSpec(
        name=name,
        scheme=scheme,
        order=int(order),
        castor_offset=castor_offset,
        parameter_variation=unc.boolean("parameter_variation", True),
        disturbance=unc.choice("disturbance", DISTURBANCES, "additive"),
        description=description,
        source=str(path),
        text=text,
        lateral_damping=lateral_damping,
    )

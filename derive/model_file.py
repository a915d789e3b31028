"""Model files: the modelling assumptions of the derivation, as data (TOML).

A model file is never executed: it is parsed with :mod:`tomllib` and
validated into :class:`ModelSpec`; a bad value names the key, the file and
what is allowed. Keys (README, "Model files"):

- ``name``: the model's name, used for ``generated/<name>/``;
- ``scheme``: ``"l-psi"`` (the paper, eq. 4-6) or ``"l-l"`` (follower keeps
  its distances to two robots, Desai's l-l scheme);
- ``order``: 2 (accelerations as inputs, eq. 3) or 1 (velocities, eq. 1);
- ``[robot] castor_offset``: ``"r"`` (the paper: the measured point is the
  front castor on the rim, eq. 4) or a number in metres;
- ``[uncertainty] parameter_variation``: the Delta_n term of eq. (3);
- ``[uncertainty] disturbance``: pi_n of eq. (3), ``"additive"`` or ``"none"``.
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from runtime.base.errors import FormationError, InputFileError

MODELS_DIR = Path(__file__).resolve().parent / "models"

SCHEMES = ("l-psi", "l-l")
ORDERS = (1, 2)
DISTURBANCES = ("additive", "none")
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")

_TOP_KEYS = {"name", "scheme", "order", "robot", "uncertainty", "description"}
_ROBOT_KEYS = {"castor_offset"}
_UNCERTAINTY_KEYS = {"parameter_variation", "disturbance"}


@dataclass(frozen=True)
class ModelSpec:
    """The validated assumptions of one model file.

    ``castor_offset`` is ``None`` for the paper's convention (offset = robot
    radius ``r``, a symbol) or a float in metres.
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
            raise FormationError(f"model file {name_or_path!r} not found")
        return p
    candidate = MODELS_DIR / f"{name_or_path}.toml"
    if not candidate.is_file():
        known = ", ".join(sorted(m.stem for m in MODELS_DIR.glob("*.toml")))
        raise FormationError(f"unknown model {name_or_path!r} (known models: {known})")
    return candidate


def available_models() -> list[str]:
    """Names of the model files shipped in ``derive/models/``, sorted."""
    return sorted(m.stem for m in MODELS_DIR.glob("*.toml"))


def load_model(name_or_path: str) -> ModelSpec:
    """Read and validate a model file (by name or path) into a :class:`ModelSpec`."""
    path = resolve_model_path(name_or_path)
    text = path.read_text(encoding="utf-8")
    return parse_model(text, path)


def parse_model(text: str, path: Path | str = "<string>") -> ModelSpec:
    """Validate the TOML text of a model file; errors name the key and the file."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FormationError(f"{path}: not valid TOML: {exc}") from None

    def fail(key: str, problem: str) -> InputFileError:
        return InputFileError(path, key, problem)

    _reject_unknown(data, _TOP_KEYS, "", fail)
    for key in ("name", "scheme", "order"):
        if key not in data:
            raise fail(key, "missing (required)")
    name = data["name"]
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise fail("name", f"must be a string of letters, digits, '-' or '_', got {name!r}")
    scheme = data["scheme"]
    if scheme not in SCHEMES:
        raise fail("scheme", f"must be one of {', '.join(map(repr, SCHEMES))}, got {scheme!r}")
    order = data["order"]
    if not isinstance(order, int) or isinstance(order, bool) or order not in ORDERS:
        raise fail(
            "order", f"must be 1 (velocity inputs) or 2 (acceleration inputs), got {order!r}"
        )
    description = data.get("description", "")
    if not isinstance(description, str):
        raise fail("description", "must be a string")

    robot = data.get("robot", {})
    if not isinstance(robot, dict):
        raise fail("robot", "must be a table")
    _reject_unknown(robot, _ROBOT_KEYS, "robot.", fail)
    raw_offset = robot.get("castor_offset", "r")
    castor_offset: float | None
    if raw_offset == "r":
        castor_offset = None
    elif isinstance(raw_offset, bool) or not isinstance(raw_offset, int | float):
        raise fail(
            "robot.castor_offset",
            f'must be "r" (the robot radius, as in the paper) or a number in metres, '
            f"got {raw_offset!r}",
        )
    else:
        castor_offset = float(raw_offset)
        if not math.isfinite(castor_offset) or castor_offset < 0:
            raise fail("robot.castor_offset", f"must be finite and >= 0, got {raw_offset!r}")

    unc = data.get("uncertainty", {})
    if not isinstance(unc, dict):
        raise fail("uncertainty", "must be a table")
    _reject_unknown(unc, _UNCERTAINTY_KEYS, "uncertainty.", fail)
    pv = unc.get("parameter_variation", True)
    if not isinstance(pv, bool):
        raise fail("uncertainty.parameter_variation", f"must be true or false, got {pv!r}")
    dist = unc.get("disturbance", "additive")
    if dist not in DISTURBANCES:
        raise fail(
            "uncertainty.disturbance",
            f"must be one of {', '.join(map(repr, DISTURBANCES))}, got {dist!r}",
        )
    return ModelSpec(
        name=name,
        scheme=scheme,
        order=int(order),
        castor_offset=castor_offset,
        parameter_variation=pv,
        disturbance=dist,
        description=description,
        source=str(path),
        text=text,
    )


def _reject_unknown(
    table: dict, allowed: set[str], prefix: str, fail: Callable[[str, str], InputFileError]
) -> None:
    for key in sorted(table):
        if key not in allowed:
            raise fail(
                prefix + key, f"unknown key (allowed: {', '.join(sorted(allowed))})"
            )

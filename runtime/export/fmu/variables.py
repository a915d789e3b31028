"""The variables of an FMU: names, value references, causality, start values, ranges.

A :class:`Group` is a block of scalar variables with one meaning (``lambda[1]``,
``lambda[2]`` of eq. 16; ``Theta0[l,q]`` of eq. 13), laid out one after the other;
:class:`Layout` numbers the groups' variables: the reals (FMI 2 ``Real``, FMI 3
``Float64``) get value references ``0, 1, ...`` in order, the integers (``Integer``,
``Int32``) the next ones, so a value reference is also the slot of the variable in the
FMU's C arrays ``r[]`` and ``i[]`` (``i[vr - FMU_NR]``). The C takes each group's first
slot from the macro ``FMU_OFF_<GROUP>``.

Names follow FMI's structured naming convention (``name[index]``, ``a.b``): every
name is checked against it (:func:`check_name`) before it reaches the XML or the C.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

from runtime.base.errors import FormationError

#: Causality / variability pairs a group can have (FMI 2 and 3 spell them alike).
KINDS = {
    "independent": ("independent", "continuous"),
    "input": ("input", "continuous"),
    "output": ("output", "discrete"),
    "fixed": ("parameter", "fixed"),
    "tunable": ("parameter", "tunable"),
}
#: The C codes of :data:`KINDS` (``FMU_KIND_*`` in the FMU's C).
KIND_CODES = {name: i for i, name in enumerate(KINDS)}

#: A name of FMI's structured convention as this project writes them: identifiers joined
#: by dots, each optionally indexed ``[1]`` / ``[1,2]``.
_PART = r"[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+(,[0-9]+)*\])?"
_NAME = re.compile(rf"{_PART}(\.{_PART})*")
#: Most characters in a variable name (the C tables hold them as string literals).
MAX_NAME = 128


def check_name(name: str) -> str:
    """``name`` if it is a structured FMI variable name of at most :data:`MAX_NAME`
    characters, else :class:`FormationError`."""
    if len(name) > MAX_NAME or _NAME.fullmatch(name) is None:
        raise FormationError(f"FMU variable name {name!r} is not a structured FMI name")
    return name


@dataclass(frozen=True)
class Group:
    """``shape`` scalar variables ``name[i]`` (``name[i,j]`` for two dimensions, ``name``
    for shape ``()``) of one ``kind`` (:data:`KINDS`), C-order, with their start values and
    the closed range ``[low, high]`` a parameter must lie in (also a finite number unless
    ``finite`` is false: an input bound may be ``inf``)."""

    key: str
    name: str
    shape: tuple[int, ...]
    kind: str
    description: str
    start: Sequence[float] = ()
    low: float = -math.inf
    high: float = math.inf
    integer: bool = False
    finite: bool = True

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise FormationError(f"unknown variable kind {self.kind!r}")
        if self.start and len(self.start) != self.size:
            raise FormationError(f"{self.name}: {len(self.start)} start values for {self.size}")

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def names(self) -> list[str]:
        """The scalar names, C-order (the last index fastest), 1-based indices."""
        if not self.shape:
            return [check_name(self.name)]
        ranges = [range(1, n + 1) for n in self.shape]
        return [
            check_name(f"{self.name}[{','.join(str(i) for i in idx)}]")
            for idx in itertools.product(*ranges)
        ]


@dataclass(frozen=True)
class Variable:
    """One scalar variable of the FMU, numbered."""

    name: str
    vr: int
    kind: str
    description: str
    start: float | None
    low: float
    high: float
    integer: bool
    finite: bool

    @property
    def causality(self) -> str:
        return KINDS[self.kind][0]

    @property
    def variability(self) -> str:
        return KINDS[self.kind][1]


@dataclass(frozen=True)
class Layout:
    """The groups of an FMU, numbered: reals first, then integers."""

    groups: tuple[Group, ...]
    variables: tuple[Variable, ...] = field(init=False)
    offsets: dict[str, int] = field(init=False)
    n_real: int = field(init=False)

    def __post_init__(self) -> None:
        ordered = [g for g in self.groups if not g.integer] + [g for g in self.groups if g.integer]
        keys = [g.key for g in ordered]
        if len(set(keys)) != len(keys):
            raise FormationError("two FMU variable groups share a key")
        variables: list[Variable] = []
        offsets: dict[str, int] = {}
        for g in ordered:
            offsets[g.key] = len(variables)
            starts: Sequence[float | None] = g.start or [None] * g.size
            for name, start in zip(g.names(), starts, strict=True):
                variables.append(
                    Variable(name, len(variables), g.kind, g.description, start,
                             g.low, g.high, g.integer, g.finite)
                )  # fmt: skip
        names = [v.name for v in variables]
        if len(set(names)) != len(names):
            raise FormationError("two FMU variables share a name")
        object.__setattr__(self, "variables", tuple(variables))
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "n_real", sum(not v.integer for v in variables))

    @property
    def n_int(self) -> int:
        return len(self.variables) - self.n_real

    def group(self, key: str) -> Group:
        return next(g for g in self.groups if g.key == key)

    def vr(self, key: str, index: int = 0) -> int:
        """The value reference of entry ``index`` (C-order) of group ``key``."""
        return self.offsets[key] + index

    def by_name(self) -> dict[str, Variable]:
        return {v.name: v for v in self.variables}

    def outputs(self) -> list[Variable]:
        return [v for v in self.variables if v.kind == "output"]

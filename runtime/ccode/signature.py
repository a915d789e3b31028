"""The signature of a generated function as the C writers see it: named inputs (a size
each) and named outputs (a shape each), with their documentation. The derivation's
``FunctionSpec`` (SymPy matrices) satisfies it; nothing here needs SymPy."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol


class InputSignature(Protocol):
    """One named input vector of a function."""

    @property
    def name(self) -> str: ...
    @property
    def doc(self) -> str: ...
    @property
    def size(self) -> int: ...
    @property
    def symbols(self) -> Sequence[object]: ...  # printed with str()


class OutputSignature(Protocol):
    """One named output matrix of a function."""

    @property
    def name(self) -> str: ...
    @property
    def doc(self) -> str: ...
    @property
    def shape(self) -> tuple[int, int]: ...


class FunctionSignature(Protocol):
    """A named function: its documentation, inputs and outputs."""

    @property
    def name(self) -> str: ...
    @property
    def doc(self) -> str: ...
    @property
    def inputs(self) -> Sequence[InputSignature]: ...
    @property
    def outputs(self) -> Sequence[OutputSignature]: ...

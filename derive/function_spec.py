"""Symbolic description of a generated function: named inputs and outputs.

This is the hand-over point between the symbolic derivation (SymPy) and the
code generator (CasADi / C): derive/ describes *what* each function computes
as SymPy matrices over declared input symbols, codegen turns that into
CasADi Functions, C sources and documentation.

Glossary: an ``Arg`` is one named input vector (e.g. ``q_i = [x_i, y_i,
theta_i]``); an ``Output`` is one named output matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class Arg:
    """One named input of a generated function: a column of SymPy symbols."""

    name: str
    symbols: tuple[sp.Symbol, ...]
    doc: str

    @property
    def size(self) -> int:
        return len(self.symbols)


@dataclass(frozen=True)
class Output:
    """One named output of a generated function: a SymPy matrix over the inputs."""

    name: str
    expr: sp.Matrix
    doc: str
    angle: bool = False  # an atan2 angle: the generated code maps -pi to pi, range (-pi, pi]

    @property
    def shape(self) -> tuple[int, int]:
        return (self.expr.rows, self.expr.cols)


@dataclass(frozen=True)
class FunctionSpec:
    """A function to generate: ``name(inputs) -> outputs`` with its documentation.

    ``doc`` cites the paper's equation numbers. Every free symbol of every
    output must be one of the inputs' symbols (checked by :meth:`free_symbol_check`).
    """

    name: str
    inputs: tuple[Arg, ...]
    outputs: tuple[Output, ...]
    doc: str

    def free_symbol_check(self) -> None:
        """Raise ``ValueError`` naming any undeclared free symbol (FormaK's habit)."""
        declared = {s for a in self.inputs for s in a.symbols}
        for out in self.outputs:
            extra = out.expr.free_symbols - declared
            if extra:
                names = ", ".join(sorted(str(s) for s in extra))
                raise ValueError(
                    f"function {self.name!r}, output {out.name!r}: undeclared symbols {names}"
                )

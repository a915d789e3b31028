"""Test vectors for the generated C self-test: inputs and CasADi's expected outputs.

The caller gives input points per function (``test_points[name]`` is a list of
``{input name: values}``); the expected outputs are computed here with the
CasADi Function (the reference the C code must reproduce). For a float build
the inputs are first rounded to float, so C and reference see the same
inputs and only the arithmetic differs. Outputs are flattened column-major,
as CasADi stores them and as the C API returns them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca

from runtime.base.names import SpecError
from runtime.ccode.c_polish import to_float32
from runtime.ccode.signature import FunctionSignature

__all__ = ["TOLERANCES", "PointsByFunction", "SelftestPoint", "evaluate_points", "round_to_real"]

# real type -> (relative, absolute) tolerance of the self-test: |got - want| <= atol + rtol*|want|.
TOLERANCES: dict[str, tuple[float, float]] = {"double": (1e-12, 1e-12), "float": (1e-4, 1e-5)}

PointsByFunction = Mapping[str, Sequence[Mapping[str, Sequence[float]]]]


@dataclass(frozen=True)
class SelftestPoint:
    """One evaluation: input values by name and expected output values by name."""

    inputs: dict[str, tuple[float, ...]]
    outputs: dict[str, tuple[float, ...]]


def round_to_real(value: float, real: str) -> float:
    """``value`` as the nearest ``real`` (``"double"`` or ``"float"``), as a Python float."""
    value = float(value)
    return to_float32(value) if real == "float" else value


def _point_inputs(
    spec: FunctionSignature, point: Mapping[str, Sequence[float]], where: str, real: str
) -> dict[str, tuple[float, ...]]:
    names = [a.name for a in spec.inputs]
    if set(point) != set(names):
        raise SpecError(f"{where}: inputs {sorted(point)} do not match {names}")
    values: dict[str, tuple[float, ...]] = {}
    for arg in spec.inputs:
        raw = [float(v) for v in point[arg.name]]
        if len(raw) != arg.size:
            raise SpecError(f"{where}: input {arg.name!r} has {len(raw)} values, needs {arg.size}")
        rounded = tuple(round_to_real(v, real) for v in raw)
        if not all(math.isfinite(v) for v in rounded):
            raise SpecError(f"{where}: input {arg.name!r} is not finite as {real}: {raw}")
        values[arg.name] = rounded
    return values


def evaluate_points(
    specs: Sequence[FunctionSignature],
    functions: Mapping[str, ca.Function],
    test_points: PointsByFunction,
    real: str,
) -> dict[str, list[SelftestPoint]]:
    """Validated inputs and expected outputs for every function, in spec order.

    Every function needs at least one point (a self-test that skips a
    function proves nothing about it); expected outputs must be finite.
    """
    unknown = sorted(set(test_points) - {s.name for s in specs})
    if unknown:
        raise SpecError(f"test points for unknown functions: {', '.join(unknown)}")
    result: dict[str, list[SelftestPoint]] = {}
    for spec in specs:
        points = test_points.get(spec.name, ())
        if not points:
            raise SpecError(f"function {spec.name!r} has no test points")
        f = functions[spec.name]
        evaluated = []
        for k, point in enumerate(points):
            where = f"test point {k} of function {spec.name!r}"
            inputs = _point_inputs(spec, point, where, real)
            values = f.call({name: ca.DM(v) for name, v in inputs.items()})
            outputs: dict[str, tuple[float, ...]] = {}
            for out in spec.outputs:
                flat = [float(v) for v in ca.densify(values[out.name]).full().ravel(order="F")]
                expected = tuple(round_to_real(v, real) for v in flat)
                if not all(math.isfinite(v) for v in expected):
                    raise SpecError(f"{where}: output {out.name!r} is not finite: {flat}")
                outputs[out.name] = expected
            evaluated.append(SelftestPoint(inputs, outputs))
        result[spec.name] = evaluated
    return result

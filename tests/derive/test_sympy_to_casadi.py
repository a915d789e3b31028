"""SymPy -> CasADi SX conversion: numbers against lambdify, errors on unsupported nodes."""

from __future__ import annotations

import random
import sys

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from derive.sympy_to_casadi import ConversionError, Converter, to_casadi
from runtime.base.errors import FormationError

X, Y, Z = sp.symbols("x y z", real=True)
SYMS = (X, Y, Z)


def _sx_map() -> tuple[dict[sp.Symbol, ca.SX], ca.SX]:
    v = ca.SX.sym("v", 3)
    return {s: v[i] for i, s in enumerate(SYMS)}, v


def _evaluate(expr: sp.Basic | sp.Matrix, point: tuple[float, ...]) -> np.ndarray:
    """expr at point through CasADi (converted) and return the dense value."""
    symbol_map, v = _sx_map()
    sx = to_casadi(expr, symbol_map, "test")
    f = ca.Function("f", [v], [sx])
    return np.array(f(ca.DM(point)), dtype=float)


def _reference(expr: sp.Basic | sp.Matrix, point: tuple[float, ...]) -> np.ndarray:
    return np.array(sp.lambdify(SYMS, expr, modules="numpy")(*point), dtype=float).reshape(
        (expr.rows, expr.cols) if isinstance(expr, sp.MatrixBase) else (1, 1)
    )


# -- random expression trees -------------------------------------------------------


def _random_tree(rng: random.Random, depth: int) -> sp.Expr:
    """A random expression that stays real and finite for |x|, |y|, |z| in [0.2, 2]."""
    if depth == 0 or rng.random() < 0.2:
        choice = rng.random()
        if choice < 0.6:
            return rng.choice(SYMS)
        if choice < 0.75:
            return sp.Integer(rng.randint(-5, 5))
        if choice < 0.9:
            return sp.Rational(rng.randint(-7, 7), rng.randint(1, 6))
        return rng.choice([sp.pi, sp.E, sp.Float(rng.uniform(-3, 3))])
    a = _random_tree(rng, depth - 1)
    b = _random_tree(rng, depth - 1)
    op = rng.randrange(17)
    safe = a**2 + sp.Rational(1, 2)  # strictly positive
    table = [
        lambda: a + b,
        lambda: a - b,
        lambda: a * b,
        lambda: a / (b**2 + 1),
        lambda: a ** rng.randint(-3, 4) if a != 0 else a,
        lambda: sp.sqrt(safe),
        lambda: safe ** sp.Rational(rng.choice([-5, -1, 1, 3]), rng.choice([2, 3])),
        lambda: sp.sin(a),
        lambda: sp.cos(a),
        lambda: sp.tan(sp.atan(a) / 2),  # |arg| < pi/4
        lambda: sp.atan2(a, b),
        lambda: sp.atan(a),
        lambda: sp.exp(sp.sin(a)),
        lambda: sp.log(safe),
        lambda: sp.Abs(a) + sp.sign(b),
        lambda: sp.Max(a, b, sp.sin(a)),
        lambda: sp.Min(a, b),
    ]
    return table[op]()


@pytest.mark.parametrize("seed", range(40))
def test_random_trees_match_lambdify(seed: int) -> None:
    rng = random.Random(seed)
    expr = sp.Matrix([[_random_tree(rng, 4) for _ in range(2)] for _ in range(2)])
    for _ in range(5):
        point = tuple(rng.choice([-1, 1]) * rng.uniform(0.2, 2.0) for _ in SYMS)
        got = _evaluate(expr, point)
        want = _reference(expr, point)
        assert np.all(np.isfinite(want)), (expr, point)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10, err_msg=str(expr))


def test_every_supported_node_type() -> None:
    expr = sp.Matrix(
        [
            X + Y,
            X * Y,
            X**3,
            X**-2,
            sp.sqrt(Y),
            Y ** sp.Rational(1, 3),
            Y ** sp.Rational(-3, 2),
            Y**0.75,
            Y**X,
            sp.sin(X),
            sp.cos(X),
            sp.tan(X),
            sp.atan2(Y, X),
            sp.atan(X),
            sp.exp(X),
            sp.log(Y),
            sp.Abs(X),
            sp.sign(X),
            sp.Max(X, Y, Z),
            sp.Min(X, Y, Z),
            sp.pi * X,
            sp.E + X,
            sp.S.Half * X,
            sp.Float("0.125") * X,
            sp.S.Zero + 0 * X,
            sp.S.One,
            sp.S.NegativeOne * X,
        ]
    )
    point = (-0.7, 1.3, 0.4)
    np.testing.assert_allclose(_evaluate(expr, point), _reference(expr, point), rtol=1e-14)


@pytest.mark.parametrize("n", [-5, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5, 7])
@pytest.mark.parametrize("base", [-2.5, -1.0, -0.3, 0.6, 3.0])
def test_integer_powers_of_negative_bases(n: int, base: float) -> None:
    got = _evaluate(X**n, (base, 1.0, 1.0))[0, 0]
    assert got == pytest.approx(base**n, rel=1e-15)


def test_negated_base_powers() -> None:
    # (-x)**3 is simplified by SymPy to -x**3; both must be exact for x < 0.
    expr = sp.Matrix([(-X) ** 3, (X - Y) ** 3, (X - Y) ** -3, 1 / (X - Y) ** 2])
    point = (-1.5, 0.5, 0.0)
    np.testing.assert_allclose(_evaluate(expr, point), _reference(expr, point), rtol=1e-15)


def test_shape_and_density() -> None:
    symbol_map, _ = _sx_map()
    sx = to_casadi(sp.Matrix([[X, 0, 0], [0, Y, 1]]), symbol_map, "m")
    assert sx.shape == (2, 3)
    assert sx.nnz() == 6  # zeros are stored, the output stays dense


def test_scalar_input() -> None:
    symbol_map, _ = _sx_map()
    assert to_casadi(X * Y, symbol_map, "s").shape == (1, 1)


def test_shared_subtrees_are_converted_once() -> None:
    symbol_map, v = _sx_map()
    shared = sp.sin(X * Y + Z)
    expr = sp.Matrix([shared**2, shared + X, sp.cos(shared)])
    conv = Converter(symbol_map)
    sx = conv.matrix(expr, "shared")
    f = ca.Function("f", [v], [sx])
    ops = [f.instruction_id(k) for k in range(f.n_instructions())]
    assert ops.count(ca.OP_SIN) == 1  # one sin node serves all three outputs


def test_converter_memo_spans_calls() -> None:
    symbol_map, _ = _sx_map()
    conv = Converter(symbol_map)
    a = conv.scalar(sp.sin(X) * Y, "a")
    b = conv.scalar(sp.sin(X) * Y, "b")
    assert ca.is_equal(a, b, 0)  # the very same node


def test_deep_tree_has_no_recursion_limit() -> None:
    expr = X
    for _ in range(400):
        expr = sp.sin(expr, evaluate=False)  # SymPy itself recurses when evaluating
    hash(expr)  # SymPy caches hashes; compute them before lowering the limit
    symbol_map, _ = _sx_map()
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(150)
    try:
        sx = to_casadi(expr, symbol_map, "deep")
    finally:
        sys.setrecursionlimit(limit)
    assert sx.shape == (1, 1)


@pytest.mark.parametrize(
    ("bad", "type_name"),
    [
        (sp.gamma(X), "gamma"),
        (sp.Function("f")(X), "undefined function f"),
        (sp.Piecewise((X, X > 0), (Y, True)), "Piecewise"),
        (sp.asin(X), "asin"),
        (X + sp.I, "ImaginaryUnit"),
        (sp.oo * X, "Infinity"),
        (sp.EulerGamma * X, "EulerGamma"),
        (sp.Derivative(sp.Function("g")(X), X), "Derivative"),
    ],
)
def test_unsupported_nodes_raise(bad: sp.Basic, type_name: str) -> None:
    symbol_map, _ = _sx_map()
    where = "function formation_terms, output G"
    with pytest.raises(ConversionError) as info:
        to_casadi(sp.Matrix([[X, Y], [bad + Z, Z]]), symbol_map, where)
    err = info.value
    assert isinstance(err, FormationError)
    assert err.node_type == type_name
    message = str(err)
    assert message.startswith("function formation_terms, output G[1,0]:")
    assert type_name in message


def test_error_text_is_shortened() -> None:
    symbol_map, _ = _sx_map()
    long_arg = sum(X**k for k in range(1, 40))
    with pytest.raises(ConversionError) as info:
        to_casadi(sp.gamma(long_arg), symbol_map, "w")
    assert len(info.value.node_text) <= 80
    assert info.value.node_text.endswith("...")


def test_undeclared_symbol_raises() -> None:
    symbol_map, _ = _sx_map()
    with pytest.raises(ConversionError, match=r"e\[0,0\]: undeclared symbol Symbol in 'w'"):
        to_casadi(sp.Matrix([X + sp.Symbol("w")]), symbol_map, "e")


def test_strings_are_not_parsed() -> None:
    symbol_map, _ = _sx_map()
    with pytest.raises(sp.SympifyError):
        Converter(symbol_map).scalar("x + 1", "s")  # type: ignore[arg-type]


def test_float_constants_keep_double_precision() -> None:
    expr = sp.Float("0.1", 30) * X + sp.Rational(1, 3)
    got = _evaluate(sp.Matrix([expr]), (1.0, 0.0, 0.0))[0, 0]
    assert got == 0.1 + 1 / 3  # exactly: constants are correctly rounded doubles

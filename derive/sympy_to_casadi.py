"""SymPy expression trees to CasADi SX, node by node (no strings, no ``eval``).

The derivation (derive/) describes every generated function as SymPy matrices;
the code generator needs them as CasADi ``SX``. This module walks the SymPy
tree and rebuilds it with CasADi operations. Only a closed set of node types
is accepted (the ones the formation model needs); anything else -- special
functions, undefined functions ``f(x)``, ``Piecewise``, relations, complex
numbers, infinities -- raises :class:`ConversionError` naming the node and
where it was found, rather than producing a silently different expression.

Glossary: a *node* is one SymPy sub-expression (``expr.func(*expr.args)``);
``symbol_map`` maps each input ``sympy.Symbol`` to its scalar ``casadi.SX``.

Supported nodes: Symbol (looked up in ``symbol_map``); Integer, Rational,
Float, pi, E; Add, Mul (negative powers become divisions), Pow (integer,
half-integer, rational, float and symbolic exponents; ``x**(1/2)`` is
``sqrt``); sin, cos, tan, atan, atan2, exp, log, Abs, sign, Max, Min.
Rational or float powers of negative bases are not real: they give NaN, as
in C's ``pow``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from functools import reduce

import casadi as ca
import sympy as sp
from sympy.core.function import AppliedUndef

from runtime.base.errors import FormationError

__all__ = ["ConversionError", "Converter", "to_casadi"]

_TEXT_LIMIT = 80


class ConversionError(FormationError):
    """A SymPy node that has no CasADi counterpart here (or an undeclared symbol)."""

    def __init__(self, node: sp.Basic, where: str, problem: str = "unsupported node") -> None:
        self.node_type = _node_type(node)
        self.node_text = _shorten(str(node))
        self.where = where
        super().__init__(f"{where}: {problem} {self.node_type} in {self.node_text!r}")


def _node_type(node: sp.Basic) -> str:
    """The node's type name; undefined functions ``f(x)`` say so."""
    if isinstance(node, AppliedUndef):
        return f"undefined function {type(node).__name__}"
    return type(node).__name__


def _shorten(text: str, limit: int = _TEXT_LIMIT) -> str:
    """``text`` cut to ``limit`` characters with an ellipsis."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


# Unary functions: SymPy class -> CasADi operation.
_UNARY: dict[type, Callable[[ca.SX], ca.SX]] = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.atan: ca.atan,
    sp.exp: ca.exp,
    sp.log: ca.log,
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,
}

# Functions of several arguments (folded left for Max/Min).
_NARY: dict[type, Callable[[list[ca.SX]], ca.SX]] = {
    sp.atan2: lambda a: ca.atan2(a[0], a[1]),
    sp.Max: lambda a: reduce(ca.fmax, a),
    sp.Min: lambda a: reduce(ca.fmin, a),
}


class Converter:
    """Converts SymPy expressions to ``casadi.SX`` with one memo for all calls.

    Shared subtrees (equal SymPy nodes) are converted once, so the CasADi
    graph shares them too; keep one converter per generated function so its
    outputs share their common parts.
    """

    def __init__(self, symbol_map: Mapping[sp.Symbol, ca.SX]) -> None:
        self._symbols = dict(symbol_map)
        self._memo: dict[sp.Basic, ca.SX] = {}

    def scalar(self, expr: sp.Basic, where: str) -> ca.SX:
        """``expr`` (a scalar SymPy expression) as a 1x1 ``casadi.SX``."""
        expr = sp.sympify(expr, strict=True)
        # Iterative post-order walk: deep trees do not hit Python's recursion limit.
        stack: list[tuple[sp.Basic, bool]] = [(expr, False)]
        while stack:
            node, children_done = stack.pop()
            if node in self._memo:
                continue
            leaf = self._leaf(node, where)
            if leaf is not None:
                self._memo[node] = leaf
            elif children_done:
                self._memo[node] = self._combine(node, where)
            else:
                self._check_node(node, where)
                stack.append((node, True))
                stack.extend((arg, False) for arg in reversed(node.args) if arg not in self._memo)
        return self._memo[expr]

    def matrix(self, expr: sp.MatrixBase | sp.Basic, where: str) -> ca.SX:
        """A SymPy matrix (or scalar) as a dense ``casadi.SX`` of the same shape.

        Elements are named ``where[r,c]`` in error messages.
        """
        if not isinstance(expr, sp.MatrixBase):
            return self.scalar(expr, where)
        out = ca.SX.zeros(expr.rows, expr.cols)
        for r in range(expr.rows):
            for c in range(expr.cols):
                out[r, c] = self.scalar(expr[r, c], f"{where}[{r},{c}]")
        return out

    # -- nodes ---------------------------------------------------------------

    def _leaf(self, node: sp.Basic, where: str) -> ca.SX | None:
        """The SX of an atom (symbol or number), ``None`` for a compound node."""
        if isinstance(node, sp.Symbol):
            if node not in self._symbols:
                raise ConversionError(node, where, "undeclared symbol")
            return self._symbols[node]
        if isinstance(node, sp.Integer):
            return ca.SX(float(int(node)))
        if isinstance(node, sp.Rational):
            return ca.SX(float(node))  # correctly rounded p/q
        if isinstance(node, sp.Float):
            value = float(node)
            if not math.isfinite(value):
                raise ConversionError(node, where, "non-finite number")
            return ca.SX(value)
        if node is sp.pi:
            return ca.SX(math.pi)
        if node is sp.E:
            return ca.SX(math.e)
        if node.is_Atom:
            raise ConversionError(node, where)
        return None

    def _check_node(self, node: sp.Basic, where: str) -> None:
        """Raise before descending into a compound node of an unsupported type."""
        func = node.func
        if func in (sp.Add, sp.Mul, sp.Pow) or func in _UNARY or func in _NARY:
            return
        raise ConversionError(node, where)

    def _combine(self, node: sp.Basic, where: str) -> ca.SX:
        """The SX of a compound node whose arguments are already converted."""
        func = node.func
        if func is sp.Add:
            return self._add(node)
        if func is sp.Mul:
            return self._mul(node)
        if func is sp.Pow:
            return self._pow(node)
        args = [self._memo[a] for a in node.args]
        if func in _UNARY:
            if len(args) != 1:
                raise ConversionError(node, where, "unexpected arity of")
            return _UNARY[func](args[0])
        return _NARY[func](args)

    def _add(self, node: sp.Add) -> ca.SX:
        """A sum; terms with a minus sign are subtracted (``a - b``, not ``a + -1*b``)."""
        total: ca.SX | None = None
        for term in node.args:
            negative = term.could_extract_minus_sign()
            value = self._negated(term) if negative else self._memo[term]
            if total is None:
                total = -value if negative else value
            else:
                total = total - value if negative else total + value
        assert total is not None
        return total

    def _negated(self, term: sp.Basic) -> ca.SX:
        """The SX of ``-term`` built from already converted parts where possible."""
        if isinstance(term, sp.Number):
            return ca.SX(float(-term))
        if term.func is sp.Mul and term.args[0] is sp.S.NegativeOne:
            rest = term.args[1:]
            return self._product(list(rest)) if len(rest) > 1 else self._memo[rest[0]]
        if term.func is sp.Mul and isinstance(term.args[0], sp.Number):
            coeff = -term.args[0]
            return ca.SX(float(coeff)) * self._product(list(term.args[1:]))
        return -self._memo[term]

    def _mul(self, node: sp.Mul) -> ca.SX:
        """A product; factors with negative exponents form the denominator."""
        factors = list(node.args)
        sign = 1.0
        if factors[0] is sp.S.NegativeOne:
            sign = -1.0
            factors = factors[1:]
        value = self._product(factors)
        return -value if sign < 0 else value

    def _product(self, factors: list[sp.Basic]) -> ca.SX:
        """``num / den`` of ``factors``, where ``den`` collects ``b**(-n)`` factors."""
        num: list[ca.SX] = []
        den: list[ca.SX] = []
        for f in factors:
            exp = f.args[1] if f.func is sp.Pow else None
            if exp is not None and exp.is_Rational and exp.is_negative:
                den.append(self._power(self._sx(f.args[0]), -exp))
            else:
                num.append(self._sx(f))
        numerator = reduce(lambda a, b: a * b, num) if num else ca.SX(1.0)
        if not den:
            return numerator
        return numerator / reduce(lambda a, b: a * b, den)

    def _sx(self, expr: sp.Basic) -> ca.SX:
        """A converted argument, converting on demand (for rebuilt sub-terms)."""
        if expr not in self._memo:
            self.scalar(expr, "<internal>")
        return self._memo[expr]

    def _pow(self, node: sp.Pow) -> ca.SX:
        base, exp = node.args
        b = self._memo[base]
        if exp.is_Rational:
            if exp.is_negative:
                return 1.0 / self._power(b, -exp)
            return self._power(b, exp)
        return ca.power(b, self._memo[exp])

    @staticmethod
    def _power(b: ca.SX, exp: sp.Rational) -> ca.SX:
        """``b**exp`` for a non-negative rational ``exp``.

        Integer exponents stay exact for negative bases (CasADi expands them
        into products); ``p/2`` uses ``sqrt``; other rationals use ``pow``.
        """
        if exp.is_Integer:
            n = int(exp)
            return ca.SX(1.0) if n == 0 else ca.constpow(b, float(n))
        if exp.q == 2:
            root = ca.sqrt(b)
            return root if exp.p == 1 else ca.constpow(b, float(exp.p // 2)) * root
        return ca.constpow(b, float(exp))


def to_casadi(
    matrix_or_expr: sp.MatrixBase | sp.Basic,
    symbol_map: Mapping[sp.Symbol, ca.SX],
    where: str,
) -> ca.SX:
    """``matrix_or_expr`` as a ``casadi.SX`` over the SX symbols of ``symbol_map``.

    ``where`` names the place for error messages, e.g.
    ``"function formation_terms, output G"`` (matrix elements add ``[r,c]``).
    Raises :class:`ConversionError` on an unsupported node or an undeclared symbol.
    """
    return Converter(symbol_map).matrix(matrix_or_expr, where)

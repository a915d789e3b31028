"""Deciding ``expr == 0`` exactly, for expressions of the formation model.

The derived and printed terms are rational functions of the separations
``e = p_m - p_bar_k`` (one per reference robot m), their norms
``l_m = sqrt(e_x**2 + e_y**2)``, the cosines and sines of the headings, the
rates, the inputs and the disturbances. :func:`canonical` rewrites an
expression over those variables (``x_m -> e_x + x_bar_k``; ``sqrt(...) -> l_m``;
``cos(theta_n) -> c_n``, ``sin(theta_n) -> s_n``), takes the numerator, and
reduces it modulo the ideal of the relations that tie them together,

    l_m**2 - e_xm**2 - e_ym**2,   c_n**2 + s_n**2 - 1.

Those generators have pairwise coprime leading monomials, so they are a
Groebner basis and the remainder is zero exactly when the expression vanishes
identically (for ``l_m > 0``). No heuristic ``simplify`` is involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.outputs import castor_point
from derive.robot import Robot


@dataclass(frozen=True)
class Canonical:
    """Numerator remainder and denominator of an expression in canonical variables."""

    numerator: sp.Expr
    denominator: sp.Expr

    @property
    def is_zero(self) -> bool:
        return self.numerator == 0


class CanonicalForm:
    """The change of variables and the relations of one formation model.

    Build it with :meth:`for_model` (or from the robots and the castor offset).
    """

    @classmethod
    def for_model(cls, model: object) -> CanonicalForm:
        """The canonical form of a :class:`derive.formation.FormationModel`."""
        return cls(model.follower, model.leaders, model.d)  # type: ignore[attr-defined]

    def __init__(self, follower: Robot, leaders: tuple[Robot, ...], d: sp.Expr) -> None:
        k = follower
        xb, yb = castor_point(k, d)
        self.robots = (*leaders, follower)
        self.shift: dict[sp.Symbol, sp.Expr] = {}
        self.norms: dict[sp.Expr, sp.Symbol] = {}
        self.separations: list[tuple[sp.Symbol, sp.Symbol, sp.Symbol]] = []
        for m in leaders:
            ex, ey = sp.symbols(f"e_x{m.label} e_y{m.label}", real=True)
            lm = sp.Symbol(f"l_{m.label}", positive=True)
            self.shift[m.q[0]] = ex + xb
            self.shift[m.q[1]] = ey + yb
            self.norms[ex**2 + ey**2] = lm
            self.separations.append((ex, ey, lm))
        self.trig: dict[sp.Expr, sp.Symbol] = {}
        self.relations: list[sp.Expr] = []
        lead_gens: list[sp.Symbol] = []
        for ex, ey, lm in self.separations:
            self.relations.append(lm**2 - ex**2 - ey**2)
            lead_gens.append(lm)
        trail_gens: list[sp.Symbol] = []
        for n in self.robots:
            c, s = sp.symbols(f"c_{n.label} s_{n.label}", real=True)
            self.trig[sp.cos(n.theta)] = c
            self.trig[sp.sin(n.theta)] = s
            self.relations.append(s**2 + c**2 - 1)
            lead_gens.append(s)
            trail_gens.append(c)
        self.lead_gens = lead_gens
        self.trail_gens = trail_gens

    def substitute(self, expr: sp.Expr) -> sp.Expr:
        """Rewrite ``expr`` in the canonical variables (no reduction yet)."""
        e = expr.xreplace(self.shift)
        e = sp.expand_trig(e) if e.has(sp.cos, sp.sin) else e
        e = e.replace(lambda a: a.is_Pow and self._norm_of(a.base) is not None, self._norm_power)
        return e.xreplace(self.trig)

    def _norm_of(self, base: sp.Expr) -> tuple[sp.Expr, sp.Symbol] | None:
        """``(c, l_m)`` when ``base == c * (e_xm**2 + e_ym**2)`` for a number ``c > 0``."""
        if not base.is_Add:
            return None
        expanded = sp.expand(base)
        for norm, lm in self.norms.items():
            ratio = sp.cancel(expanded / norm)
            if ratio.is_number and ratio.is_positive:
                return ratio, lm
        return None

    def _norm_power(self, a: sp.Pow) -> sp.Expr:
        scale, lm = self._norm_of(a.base)  # type: ignore[misc]
        return scale**a.exp * lm ** (2 * a.exp)

    def reduce(self, expr: sp.Expr, extra: dict[sp.Symbol, sp.Expr] | None = None) -> Canonical:
        """Canonical numerator (reduced modulo the relations) and denominator."""
        e = self.substitute(expr)
        if extra:
            e = e.xreplace(extra)
        num, den = sp.fraction(sp.together(e))
        num = sp.expand(num)
        if num == 0:
            return Canonical(sp.S.Zero, den)
        others = sorted(num.free_symbols - set(self.lead_gens) - set(self.trail_gens), key=str)
        gens = [*self.lead_gens, *self.trail_gens, *others]
        _, rem = sp.reduced(num, self.relations, *gens, order="grevlex")
        return Canonical(sp.expand(rem), den)

    def is_zero(self, expr: sp.Expr, extra: dict[sp.Symbol, sp.Expr] | None = None) -> bool:
        """Exact test of ``expr == 0`` on the model's configuration space."""
        return self.reduce(expr, extra).is_zero

    def closed_form(self, expr: sp.Expr) -> sp.Expr:
        """A compact form of ``expr`` over ``l_m``, ``e_m``, ``c_n``, ``s_n`` (reduced)."""
        red = self.reduce(expr)
        return sp.factor(sp.cancel(red.numerator / red.denominator))

    def constrained(self, v_symbols: dict[str, sp.Symbol]) -> dict[sp.Symbol, sp.Expr]:
        """Constraint (2) in canonical variables: ``xdot_n = v_n c_n``, ``ydot_n = v_n s_n``."""
        out: dict[sp.Symbol, sp.Expr] = {}
        for n in self.robots:
            v = v_symbols[n.label]
            out[n.dq[0]] = v * self.trig[sp.cos(n.theta)]
            out[n.dq[1]] = v * self.trig[sp.sin(n.theta)]
        return out


def to_state(canon: CanonicalForm, expr: sp.Expr) -> sp.Expr:
    """Map an expression in canonical variables back to poses (inverse of ``substitute``)."""
    back: dict[sp.Symbol, sp.Expr] = {}
    for (ex, ey, lm), m_x, m_y in zip(
        canon.separations, list(canon.shift)[0::2], list(canon.shift)[1::2], strict=True
    ):
        sep_x = m_x - (canon.shift[m_x] - ex)
        sep_y = m_y - (canon.shift[m_y] - ey)
        back[ex] = sep_x
        back[ey] = sep_y
        back[lm] = sp.sqrt(sep_x**2 + sep_y**2)
    for trig, sym in canon.trig.items():
        back[sym] = trig
    return expr.xreplace(back)

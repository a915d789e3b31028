"""Derived terms written for reading: in the paper's variables where that is short.

For the l-psi scheme the separation is written back in polar form,
``e = -l [cos(psi + theta_i), sin(psi + theta_i)]``, and ``psi + theta_i - theta_k``
is named ``phi`` (eq. 7). Long entries (the drift F) are shown in the canonical
variables of :mod:`derive.identity`: ``e_x, e_y`` the separation leader centre minus
follower castor, ``l`` its norm, ``c_n, s_n`` the cosine and sine of ``theta_n``.
"""

from __future__ import annotations

import sympy as sp

from derive import paper
from derive.formation import FormationModel
from derive.identity import CanonicalForm

PHI = sp.Symbol("phi", real=True)
_POLAR_LIMIT = 150  # operations above which trigsimp is not attempted


def readable(model: FormationModel, expr: sp.Expr) -> sp.Expr:
    """A short, exact rewriting of a derived entry for the report."""
    canon = CanonicalForm.for_model(model)
    closed = canon.closed_form(expr)
    names = {"i": ("ik",), "j": ("jk",)}
    if model.spec.scheme != "l-psi" or sp.count_ops(closed) > _POLAR_LIMIT:
        rename = {}
        for (ex, ey, lm), m in zip(canon.separations, model.leaders, strict=True):
            sub = names[m.label][0]
            rename[ex] = sp.Symbol(f"e_x{sub}", real=True)
            rename[ey] = sp.Symbol(f"e_y{sub}", real=True)
            rename[lm] = sp.Symbol(f"l_{sub}", positive=True)
        return closed.xreplace(rename)
    ex, ey, lm = canon.separations[0]
    back = {
        ex: -paper.l * sp.cos(paper.psi + paper.theta_i),
        ey: -paper.l * sp.sin(paper.psi + paper.theta_i),
        lm: paper.l,
    }
    back.update({sym: trig for trig, sym in canon.trig.items()})
    polar = sp.trigsimp(sp.expand(closed.xreplace(back)))
    return polar.xreplace({paper.psi + paper.theta_i - paper.theta_k: PHI})


def latex_matrix(model: FormationModel, M: sp.Matrix) -> str:
    """LaTeX of a derived matrix, entry by entry through :func:`readable`."""
    return sp.latex(M.applyfunc(lambda e: readable(model, e)), mat_delim="[")


def latex_printed(M: sp.Matrix) -> str:
    """LaTeX of a printed term, with ``psi + theta_i - theta_k`` named ``phi``."""
    rep = {paper.psi + paper.theta_i - paper.theta_k: PHI}
    return sp.latex(M.applyfunc(lambda e: e.xreplace(rep)), mat_delim="[")

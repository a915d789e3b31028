"""The audit: each printed term of eq. (7) against the derivation.

Every term is compared exactly (:mod:`derive.identity`) and numerically at
seeded random states, once with velocities that satisfy the nonholonomic
constraint (2) and once with slipping velocities that don't. A term *holds*
when it equals the derived term in both regimes; otherwise it *differs*,
and the record says in which regime and by how much.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp

from derive import paper
from derive.formation import FormationModel, rate_of
from derive.identity import CanonicalForm
from derive.outputs import l_psi
from derive.robot import Robot

N_SAMPLES = 48
SEED = 20241213
NUMERIC_TOL = 1e-9


@dataclass(frozen=True)
class TermVerdict:
    """The verdict on one printed term."""

    name: str
    equation: str
    verdict: str  # "holds" | "differs" | "not-applicable"
    exact_constrained: bool | None  # identity with (2) substituted
    exact_slipping: bool | None  # identity for arbitrary velocities
    numeric_constrained: float | None  # max |derived - printed| at random states with (2)
    numeric_slipping: float | None
    residual: str
    note: str = ""

    def to_json(self) -> dict:
        return {
            "verdict": self.verdict,
            "residual": self.residual,
            "equation": self.equation,
            "exact_constrained": self.exact_constrained,
            "exact_slipping": self.exact_slipping,
            "numeric_constrained": self.numeric_constrained,
            "numeric_slipping": self.numeric_slipping,
            "note": self.note,
        }


@dataclass(frozen=True)
class _Pair:
    derived: sp.Expr
    printed: sp.Expr  # in the paper's variables, for reference robot ``leader``
    leader: Robot


def _rename_leader(expr: sp.Expr, m: Robot) -> sp.Expr:
    """The printed expression written for reference robot ``m`` instead of ``i``."""
    if m.label == "i":
        return expr
    names = ["theta", "dx", "dy", "dtheta"]
    rep = {sp.Symbol(f"{n}_i", real=True): sp.Symbol(f"{n}_{m.label}", real=True) for n in names}
    for c in ("x", "y", "theta"):
        rep[sp.Symbol(f"pi_i{c}", real=True)] = sp.Symbol(f"pi_{m.label}{c}", real=True)
    return expr.xreplace(rep)


def as_modelled(expr: sp.Expr, model: FormationModel) -> sp.Expr:
    """A printed term under the model's own disturbance: each robot's ``pi_n`` symbols
    replaced by the ``pi_n`` of eq. (3) as the model has it (:func:`derive.robot.make_robot`:
    unchanged for ``"additive"``, projected on the heading for ``"matched"``, zero for
    ``"none"``). The paper's P of eq. (7) is written for its additive ``pi``; a model
    without it is compared with what its own ``pi`` makes of the printed term."""
    rep = {}
    for n in model.robots:
        rep.update({sym: value for sym, value in zip(n.pi_symbols, n.pi, strict=True)})
    return expr.xreplace(rep)


def disturbance_note(model: FormationModel) -> str:
    """What :func:`as_modelled` did to a printed P term, for the verdict's note."""
    kind = model.spec.disturbance
    if kind == "none":
        return (
            'P holds only the disturbance pi, which is zero in this model (disturbance = "none"): '
            "the printed term is compared with pi = 0"
        )
    if kind == "matched":
        return (
            "compared with this model's matched pi (the part along each heading and on the "
            'rotation, disturbance = "matched") in the printed term'
        )
    return ""


class _PaperVariables:
    """l, psi and their rates for each reference robot, symbolically and numerically."""

    def __init__(self, model: FormationModel, canon: CanonicalForm) -> None:
        self.model = model
        self.canon = canon
        self.geometry: dict[str, tuple[sp.Matrix, sp.Matrix]] = {}
        for m in model.leaders:
            out = l_psi(m, model.follower, model.d).exprs
            self.geometry[m.label] = (out, rate_of(out, (m, model.follower)))

    def canonical(self, printed: sp.Expr, m: Robot) -> sp.Expr:
        """The printed expression (reference robot m) in the canonical variables."""
        idx = [lbl for lbl in self.geometry].index(m.label)
        ex, ey, lm = self.canon.separations[idx]
        c = self.canon.trig[sp.cos(m.theta)]
        s = self.canon.trig[sp.sin(m.theta)]
        _, rate = self.geometry[m.label]
        expr = sp.expand_trig(as_modelled(_rename_leader(printed, m), self.model))
        return expr.xreplace(
            {
                sp.cos(paper.psi): -(ex * c + ey * s) / lm,
                sp.sin(paper.psi): -(ey * c - ex * s) / lm,
                paper.l: lm,
                paper.dl: self.canon.substitute(rate[0]),
                paper.dpsi: self.canon.substitute(rate[1]),
            }
        )


def _model_symbols(model: FormationModel) -> list[sp.Symbol]:
    syms: list[sp.Symbol] = [model.r]
    for n in model.robots:
        syms += [*n.q, *n.dq, *n.pi_symbols]
    return syms


def _random_states(model: FormationModel, constrained: bool) -> np.ndarray:
    """Seeded random states (rows over :func:`_model_symbols`): robots 0.3-2 m from the follower.

    The follower is the last robot; every other robot is placed at a distance of
    0.3-2 m from it, so separations stay well away from l = 0.
    """
    rng = np.random.default_rng(SEED + int(constrained))
    rows: list[list[float]] = []
    while len(rows) < N_SAMPLES:
        row = [rng.uniform(0.03, 0.2)]
        follower_xy = rng.uniform(-2, 2, size=2)
        for n in model.robots:
            if n is model.follower:
                xy = follower_xy
            else:
                dist, ang = rng.uniform(0.3, 2.0), rng.uniform(-np.pi, np.pi)
                xy = follower_xy + dist * np.array([np.cos(ang), np.sin(ang)])
            q = [xy[0], xy[1], rng.uniform(-np.pi, np.pi)]
            if constrained:
                v = rng.normal()
                dq = [v * np.cos(q[2]), v * np.sin(q[2]), rng.normal()]
            else:
                dq = list(rng.normal(size=3))
            row += q + dq + list(rng.normal(size=3))
        rows.append(row)
    states = np.array(rows)
    return states


def _pairs(model: FormationModel, name: str) -> list[_Pair] | str:
    """What to compare for term ``name``, or why the printed term does not apply."""
    P = paper.PRINTED_TERMS
    two_orders = model.spec.order == 2
    if model.spec.scheme == "l-psi":
        i = model.leaders[0]
        table: dict[str, list[_Pair] | str] = {
            "G": [_Pair(model.G[a, b], P["G"].expr[a, b], i) for a in range(2) for b in range(2)],
            "L": [
                _Pair(model.L[0][a, b], P["L"].expr[a, b], i) for a in range(2) for b in range(2)
            ],
            "F1": [_Pair(model.F[0], P["F1"].expr[0], i)] if two_orders else _NO_DRIFT,
            "F2": [_Pair(model.F[1], P["F2"].expr[0], i)] if two_orders else _NO_DRIFT,
            "P1": [_Pair(model.P[0], P["P1"].expr[0], i)],
            "P2": [_Pair(model.P[1], P["P2"].expr[0], i)],
        }
        return table[name]
    # l-l: each distance row m is the paper's l-row written for reference robot m.
    if name in ("F2", "P2"):
        return "the l-l scheme has no psi output; the printed psi-row does not apply"
    if name in ("F1",) and not two_orders:
        return _NO_DRIFT
    pairs: list[_Pair] = []
    for row, m in enumerate(model.leaders):
        if name == "G":
            pairs += [_Pair(model.G[row, b], P["G"].expr[0, b], m) for b in range(2)]
        elif name == "L":
            for col, Lm in enumerate(model.L):
                for b in range(2):
                    printed = P["L"].expr[0, b] if col == row else sp.S.Zero
                    pairs.append(_Pair(Lm[row, b], printed, m))
        elif name == "F1":
            pairs.append(_Pair(model.F[row], P["F1"].expr[0], m))
        elif name == "P1":
            pairs.append(_Pair(model.P[row], P["P1"].expr[0], m))
    return pairs


_NO_DRIFT = "order 1 (velocity inputs): the kinematic model has no drift term F"


def _lambdas(model: FormationModel, pv: _PaperVariables, pair: _Pair) -> tuple[Callable, Callable]:
    syms = _model_symbols(model)
    derived = sp.lambdify(syms, pair.derived, "numpy")
    out, rate = pv.geometry[pair.leader.label]
    geom = sp.lambdify(syms, [out[0], out[1], rate[0], rate[1]], "numpy")
    printed_expr = as_modelled(_rename_leader(pair.printed, pair.leader), model)
    printed = sp.lambdify([*paper.PAPER_VARIABLES, *syms], printed_expr, "numpy")

    def printed_at(*state: float) -> float:
        lv, psiv, dlv, dpsiv = geom(*state)
        return printed(lv, psiv, dlv, dpsiv, *state)

    return derived, printed_at


def compare_term(model: FormationModel, name: str) -> TermVerdict:
    """Exact and numeric comparison of the printed term ``name`` with the derivation."""
    equation = paper.PRINTED_TERMS[name].equation
    pairs = _pairs(model, name)
    if isinstance(pairs, str):
        return TermVerdict(name, equation, "not-applicable", None, None, None, None, "-", pairs)
    canon = CanonicalForm.for_model(model)
    pv = _PaperVariables(model, canon)
    speeds = {n.label: sp.Symbol(f"vc_{n.label}", real=True) for n in model.robots}
    constraint = canon.constrained(speeds)
    exact_c = exact_s = True
    worst: tuple[int, sp.Expr] | None = None
    num_c = num_s = 0.0
    states = {True: _random_states(model, True), False: _random_states(model, False)}
    for pair in pairs:
        diff = canon.substitute(pair.derived) - pv.canonical(pair.printed, pair.leader)
        red_s = canon.reduce(diff)
        red_c = canon.reduce(diff, constraint)
        exact_s &= red_s.is_zero
        exact_c &= red_c.is_zero
        if not red_s.is_zero:
            size = sp.count_ops(red_s.numerator)
            if worst is None or size < worst[0]:
                worst = (size, sp.cancel(red_s.numerator / red_s.denominator))
        derived, printed = _lambdas(model, pv, pair)
        for constrained, X in states.items():
            err = max(abs(float(derived(*x)) - float(printed(*x))) for x in X)
            if constrained:
                num_c = max(num_c, err)
            else:
                num_s = max(num_s, err)
    holds = exact_c and exact_s
    if holds:
        residual = "0"
        note = "identical, with and without constraint (2)"
    else:
        residual = _short(worst[1]) if worst else "0"
        if exact_c:
            note = "holds only under constraint (2); differs for slipping velocities"
        else:
            note = "differs even under constraint (2)"
    if name in ("P1", "P2") and disturbance_note(model):
        note += "; " + disturbance_note(model)
    if name == "P2":
        note += "; " + paper.PRINTED_TERMS["P2"].note
    return TermVerdict(
        name,
        equation,
        "holds" if holds else "differs",
        exact_c,
        exact_s,
        float(num_c),
        float(num_s),
        residual,
        note,
    )


def _short(expr: sp.Expr, limit: int = 400) -> str:
    text = str(expr)
    if len(text) <= limit:
        return text
    return f"nonzero rational function ({sp.count_ops(expr)} operations; too long to print)"


TERM_NAMES = ("G", "L", "F1", "F2", "P1", "P2")


def audit_terms(model: FormationModel) -> list[TermVerdict]:
    """Verdicts on G, L, F1, F2, P1, P2 of eq. (7) for the model."""
    return [compare_term(model, n) for n in TERM_NAMES]

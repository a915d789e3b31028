"""The derivation of eq. (7), its exact prover, the audit verdicts and Remark 4.

Every verdict the tool gives is checked against our own evaluation: the
printed terms of :mod:`derive.paper` are evaluated with l, psi, l', psi'
computed here from the poses and rates (eq. 4-6, by hand), and compared with
the derived G, L, F, P at seeded random states, once with velocities that
satisfy eq. (2) and once with slipping ones.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest
import sympy as sp

from derive import paper
from derive.audit import compare_term
from derive.formation import derive
from derive.identity import CanonicalForm
from derive.initial_states import check_all
from derive.model_file import load_model, parse_model
from derive.remark4 import analyse

NUM_TOL = 1e-9  # double-precision evaluation of expressions of ~1e3 operations


@pytest.fixture(scope="module")
def models(derivations):
    return {name: derivations.model(name) for name in ("paper", "l-l", "kinematic")}


@pytest.fixture(scope="module")
def remarks(derivations):
    return {name: derivations.remark4(name) for name in ("paper", "l-l", "kinematic")}


def _paper_text(**changes: str) -> str:
    text = (load_model("paper").text).replace('name = "paper"', 'name = "variant"')
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    return text


@pytest.fixture(scope="module")
def offset_model(tmp_path_factory):
    """The paper's model with castor_offset = 0.1 m, read from a file."""
    path = tmp_path_factory.mktemp("models") / "offset.toml"
    path.write_text(_paper_text(**{'castor_offset = "r"': "castor_offset = 0.1"}), encoding="utf-8")
    return derive(load_model(str(path)))


# --- our own numbers ---------------------------------------------------------------------


def model_symbols(model) -> list[sp.Symbol]:
    syms = [model.r]
    for n in model.robots:
        syms += [*n.q, *n.dq, *n.pi_symbols]
    return syms


def random_states(model, rng: np.random.Generator, n: int, constrained: bool) -> list[dict]:
    """States as {symbol: value}; r in [0.03, 0.2]; every castor-to-centre distance > 0.3."""
    out = []
    while len(out) < n:
        st = {model.r: rng.uniform(0.03, 0.2)}
        for rb in model.robots:
            x, y, th = rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)
            if constrained:
                v = rng.normal()
                dx, dy = v * np.cos(th), v * np.sin(th)
            else:
                dx, dy = rng.normal(size=2)
            st.update(zip(rb.q, (x, y, th), strict=True))
            st.update(zip(rb.dq, (dx, dy, rng.normal()), strict=True))
            st.update(zip(rb.pi_symbols, rng.normal(size=3), strict=True))
        if all(rel_state(model, st, m)[0] > 0.3 for m in model.leaders):
            out.append(st)
    return out


def rel_state(model, st: dict, leader, offset: float | None = None) -> tuple[float, ...]:
    """(l, psi, l', psi') of leader m and follower k, by hand from eq. (4)-(6)."""
    k = model.follower
    d = st[model.r] if offset is None else offset
    xi, yi, thi = (st[s] for s in leader.q)
    dxi, dyi, dthi = (st[s] for s in leader.dq)
    xk, yk, thk = (st[s] for s in k.q)
    dxk, dyk, dthk = (st[s] for s in k.dq)
    ex, ey = xi - xk - d * math.cos(thk), yi - yk - d * math.sin(thk)
    dex, dey = dxi - dxk + d * dthk * math.sin(thk), dyi - dyk - d * dthk * math.cos(thk)
    l_ik = math.hypot(ex, ey)
    psi = math.pi + math.atan2(ey, ex) - thi
    return l_ik, psi, (ex * dex + ey * dey) / l_ik, (ex * dey - ey * dex) / l_ik**2 - dthi


PAPER_ARGS = (
    paper.l,
    paper.psi,
    paper.dl,
    paper.dpsi,
    paper.r,
    paper.theta_i,
    paper.theta_k,
    paper.dx_i,
    paper.dy_i,
    paper.dtheta_i,
    paper.dx_k,
    paper.dy_k,
    paper.dtheta_k,
    paper.pi_ix,
    paper.pi_iy,
    paper.pi_itheta,
    paper.pi_kx,
    paper.pi_ky,
    paper.pi_ktheta,
)


def printed_value(expr: sp.Expr, model, st: dict) -> float:
    """A printed term of eq. (7) (paper's variables) at state st, with our own l, psi, l', psi'."""
    i, k = model.leaders[0], model.follower
    f = _compiled(PAPER_ARGS, expr)
    l_ik, psi, dl, dpsi = rel_state(model, st, i)
    return float(
        f(
            l_ik,
            psi,
            dl,
            dpsi,
            st[model.r],
            st[i.q[2]],
            st[k.q[2]],
            *(st[s] for s in i.dq),
            *(st[s] for s in k.dq),
            *(st[s] for s in i.pi_symbols),
            *(st[s] for s in k.pi_symbols),
        )
    )


@functools.cache
def _compiled(args: tuple[sp.Symbol, ...], expr: sp.Expr):
    assert expr.free_symbols <= set(args), expr.free_symbols - set(args)
    return sp.lambdify(args, expr, "math")


def derived_value(expr: sp.Expr, model, st: dict) -> float:
    syms = tuple(model_symbols(model))
    return float(_compiled(syms, expr)(*(st[s] for s in syms)))


def derived_term(model, name: str) -> list[tuple[sp.Expr, sp.Expr]]:
    """(derived, printed) entry pairs of term `name` for the l-psi model."""
    P = paper.PRINTED_TERMS
    if name in ("G", "L"):
        M = model.G if name == "G" else model.L[0]
        return [(M[a, b], P[name].expr[a, b]) for a in range(2) for b in range(2)]
    vec = model.F if name[0] == "F" else model.P
    return [(vec[int(name[1]) - 1], P[name].expr[0])]


def max_printed_error(model, name: str, constrained: bool, seed: int = 5) -> float:
    """max over 12 random states of |derived - printed| / max(1, |derived|), by our evaluation."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for st in random_states(model, rng, 12, constrained):
        for der, pr in derived_term(model, name):
            a, b = derived_value(der, model, st), printed_value(pr, model, st)
            worst = max(worst, abs(a - b) / max(1.0, abs(a)))
    return worst


# --- residual identity and the prover ------------------------------------------------------


@pytest.mark.parametrize("name", ["paper", "l-l", "kinematic"])
def test_residual_of_eq7_is_identically_zero(models, name):
    assert models[name].residual_zero is True


#: The paper's assumptions (l-psi, second order, parameter variation, additive d) run by
#: default; the other 15 combinations are derived in ``make bench`` (``slow``).
PAPER_ASSUMPTIONS = ("l-psi", 2, "true", "additive")


@pytest.mark.parametrize(
    "scheme, order, pv, dist",
    [
        c if c == PAPER_ASSUMPTIONS else pytest.param(*c, marks=pytest.mark.slow)
        for c in itertools.product(
            ["l-psi", "l-l"], [1, 2], ["true", "false"], ["additive", "none"]
        )
    ],
)
def test_residual_zero_for_every_combination_of_assumptions(tmp_path, scheme, order, pv, dist):
    text = (
        f'name = "combo"\nscheme = "{scheme}"\norder = {order}\n[robot]\ncastor_offset = 0.07\n'
        f'[uncertainty]\nparameter_variation = {pv}\ndisturbance = "{dist}"\n'
    )
    model = derive(parse_model(text, tmp_path / "combo.toml"))
    assert model.residual_zero is True
    if dist == "none":
        assert all(e == 0 for e in model.P)
    else:
        assert any(e != 0 for e in model.P)
    if order == 1:
        assert all(e == 0 for e in model.F)


def test_prover_accepts_true_identities(models):
    m = models["paper"]
    canon = CanonicalForm.for_model(m)
    i, k = m.leaders[0], m.follower
    c, s = sp.cos(k.theta), sp.sin(k.theta)
    assert canon.is_zero(c**2 + s**2 - 1)
    assert canon.is_zero(s**4 - (1 - c**2) ** 2)
    assert canon.is_zero(
        sp.cos(k.theta + i.theta)
        - sp.cos(k.theta) * sp.cos(i.theta)
        + sp.sin(k.theta) * sp.sin(i.theta)
    )
    # det(G) - r / l, with l written out from eq. (4)
    l_ik = sp.sqrt((i.q[0] - k.q[0] - m.r * c) ** 2 + (i.q[1] - k.q[1] - m.r * s) ** 2)
    assert canon.is_zero(m.G.det() - m.r / l_ik)
    # the residual of eq. (7), rebuilt here
    res = m.accel - (m.G * k.effective_input() + m.L[0] * i.effective_input() + m.F + m.P)
    assert all(canon.is_zero(e) for e in res)


def test_prover_rejects_false_identities(models):
    """Mutation: the prover can say no, also to changes far below any numeric tolerance."""
    m = models["paper"]
    canon = CanonicalForm.for_model(m)
    i, k = m.leaders[0], m.follower
    c, s = sp.cos(k.theta), sp.sin(k.theta)
    assert not canon.is_zero(m.F[0] * 1.0001 - m.F[0])
    assert not canon.is_zero(m.F[0] * sp.Rational(10001, 10000) - m.F[0])
    assert not canon.is_zero(c**2 + s**2 - 1 + sp.Rational(1, 10**12) * k.dq[0])
    assert not canon.is_zero(s**3 - s)  # = -s c^2
    l_ik = sp.sqrt((i.q[0] - k.q[0] - m.r * c) ** 2 + (i.q[1] - k.q[1] - m.r * s) ** 2)
    assert not canon.is_zero(m.G.det() - 2 * m.r / l_ik)
    res = m.accel - (m.G * k.effective_input() + m.L[0] * i.effective_input() + m.F + m.P)
    bumped = res[1] + sp.Rational(1, 10**9) * k.dq[0] * k.dq[2]
    assert not canon.is_zero(bumped)
    # dropping the Delta channel (I + Delta) -> I leaves a nonzero residual
    res_nominal = m.accel - (m.G * k.u + m.L[0] * i.u + m.F + m.P)
    assert not canon.is_zero(res_nominal[0])


# --- the audit against the transcription -------------------------------------------------

TERMS = ("G", "L", "F1", "F2", "P1", "P2")


@pytest.mark.parametrize("name", TERMS)
def test_paper_term_verdict_and_our_own_evaluation(models, name):
    m = models["paper"]
    v = compare_term(m, name)
    assert v.verdict == "holds"
    assert v.exact_constrained is True and v.exact_slipping is True
    assert v.numeric_constrained < 1e-9 and v.numeric_slipping < 1e-9
    assert v.residual == "0"
    # our own check: the printed term, evaluated with our l, psi, l', psi', equals the derived
    assert max_printed_error(m, name, constrained=True) < NUM_TOL
    assert max_printed_error(m, name, constrained=False) < NUM_TOL


def test_l_l_verdicts(models):
    m = models["l-l"]
    verdicts = {n: compare_term(m, n).verdict for n in TERMS}
    assert verdicts == {
        "G": "holds",
        "L": "holds",
        "F1": "holds",
        "F2": "not-applicable",
        "P1": "holds",
        "P2": "not-applicable",
    }
    # our own check of the l-row for the second reference robot j: row 1 of G is the
    # printed l-row of G written for j (G depends only on the follower's castor geometry)
    rng = np.random.default_rng(3)
    for st in random_states(m, rng, 6, constrained=False):
        j = m.leaders[1]
        l_jk, psi_j, *_ = rel_state(m, st, j)
        phi = psi_j + st[j.q[2]] - st[m.follower.q[2]]
        expect = [math.cos(phi), st[m.r] * math.sin(phi)]
        got = [derived_value(m.G[1, b], m, st) for b in range(2)]
        assert np.allclose(got, expect, rtol=0, atol=1e-12)


def test_kinematic_verdicts(models):
    m = models["kinematic"]
    verdicts = {n: compare_term(m, n).verdict for n in TERMS}
    assert verdicts == {
        "G": "holds",
        "L": "holds",
        "F1": "not-applicable",
        "F2": "not-applicable",
        "P1": "holds",
        "P2": "holds",
    }


def _mutated(monkeypatch, name: str, expr: sp.Expr) -> None:
    old = paper.PRINTED_TERMS[name]
    new = paper.PrintedTerm(old.name, old.equation, sp.Matrix([expr]), old.note)
    monkeypatch.setitem(paper.PRINTED_TERMS, name, new)


def test_mutated_printed_term_differs(models, monkeypatch):
    """2 psi' theta_i' l -> -2 psi' theta_i' l in F1: the tool and our evaluation both object."""
    m = models["paper"]
    wrong = paper.F1_printed - 4 * paper.dpsi * paper.dtheta_i * paper.l
    _mutated(monkeypatch, "F1", wrong)
    v = compare_term(m, "F1")
    assert v.verdict == "differs"
    assert v.exact_constrained is False and v.exact_slipping is False
    assert v.numeric_constrained > 1e-3 and v.numeric_slipping > 1e-3
    assert v.residual != "0"
    assert max_printed_error(m, "F1", constrained=True) > 1e-3
    assert max_printed_error(m, "F1", constrained=False) > 1e-3


def test_mutation_that_only_rolling_hides_differs_when_slipping(models, monkeypatch):
    """Add theta_k' * (-sin(theta_k) x_k' + cos(theta_k) y_k'), zero under eq. (2)."""
    m = models["paper"]
    slip = -sp.sin(paper.theta_k) * paper.dx_k + sp.cos(paper.theta_k) * paper.dy_k
    _mutated(monkeypatch, "F2", paper.F2_printed + paper.dtheta_k * slip)
    v = compare_term(m, "F2")
    assert v.verdict == "differs"
    assert v.exact_constrained is True and v.exact_slipping is False
    assert v.numeric_constrained < 1e-9 < 1e-3 < v.numeric_slipping
    assert "only under constraint (2)" in v.note
    assert max_printed_error(m, "F2", constrained=True) < NUM_TOL
    assert max_printed_error(m, "F2", constrained=False) > 1e-3


def test_mutated_matrix_entry_differs(models, monkeypatch):
    m = models["paper"]
    old = paper.PRINTED_TERMS["G"]
    G = old.expr.copy()
    G[0, 1] = -G[0, 1]
    monkeypatch.setitem(paper.PRINTED_TERMS, "G", paper.PrintedTerm("G", old.equation, G))
    assert compare_term(m, "G").verdict == "differs"
    assert max_printed_error(m, "G", constrained=True) > 1e-3


# --- Remark 4 ----------------------------------------------------------------------------


def _G_at(model, st: dict) -> np.ndarray:
    return np.array([[derived_value(model.G[a, b], model, st) for b in range(2)] for a in range(2)])


def test_det_G_equals_r_over_l(models, remarks):
    m, rem = models["paper"], remarks["paper"]
    assert rem.paper_claim_holds is True
    assert rem.singular_everywhere is False
    rng = np.random.default_rng(8)
    for st in random_states(m, rng, 20, constrained=False):
        l_ik = rel_state(m, st, m.leaders[0])[0]
        assert np.linalg.det(_G_at(m, st)) == pytest.approx(st[m.r] / l_ik, rel=1e-12)
        assert derived_value(rem.det_G_state, m, st) == pytest.approx(st[m.r] / l_ik, rel=1e-12)


def test_castor_offset_other_than_r_breaks_the_papers_det(offset_model):
    m = offset_model
    rem = analyse(m)
    assert rem.paper_claim_holds is False
    assert rem.singular_everywhere is False and rem.inverse_verified is True
    assert any("does not hold" in c for c in rem.conditions)
    assert m.residual_zero is True
    rng = np.random.default_rng(9)
    for st in random_states(m, rng, 10, constrained=False):
        st[m.r] = 0.05  # the robot radius of §4; the castor is at 0.1 m
        l_01 = rel_state(m, st, m.leaders[0], offset=0.1)[0]
        det = np.linalg.det(_G_at(m, st))
        assert det == pytest.approx(0.1 / l_01, rel=1e-12)
        assert det == pytest.approx(2 * st[m.r] / l_01, rel=1e-12)  # not r / l


def test_l_l_det_vanishes_when_castor_collinear_with_leaders(models, remarks):
    m, rem = models["l-l"], remarks["l-l"]
    assert rem.paper_claim_holds is False and rem.singular_everywhere is False
    i, j, k = m.leaders[0], m.leaders[1], m.follower
    r, thk = 0.05, 0.7
    castor = np.array([1.0, 0.3])  # on the line through i = (0, 0) and j = (2, 0.6)
    st = {s: 0.0 for s in model_symbols(m)}  # rates and disturbances: G does not use them
    st[m.r] = r
    st.update(zip(i.q, (0.0, 0.0, 0.2), strict=True))
    st.update(zip(j.q, (2.0, 0.6, -1.0), strict=True))
    xk, yk = castor - r * np.array([np.cos(thk), np.sin(thk)])
    st.update(zip(k.q, (xk, yk, thk), strict=True))
    assert abs(np.linalg.det(_G_at(m, st))) < 1e-14
    # moved off the line by 0.2 m normal to it: det = r (e_i x e_j) / (l_i l_j), by hand
    n = np.array([-0.6, 2.0]) / np.hypot(0.6, 2.0)
    castor2 = castor + 0.2 * n
    xk, yk = castor2 - r * np.array([np.cos(thk), np.sin(thk)])
    st.update(zip(k.q, (xk, yk, thk), strict=True))
    ei, ej = np.array([0.0, 0.0]) - castor2, np.array([2.0, 0.6]) - castor2
    expect = r * (ei[0] * ej[1] - ei[1] * ej[0]) / (np.linalg.norm(ei) * np.linalg.norm(ej))
    assert abs(expect) > 1e-3
    assert np.linalg.det(_G_at(m, st)) == pytest.approx(expect, rel=1e-12)


def test_l_l_invertibility_identities_are_proved_and_hold_numerically(models, remarks):
    """det G = r sin(gamma_k) and Heron's identity (Remark 4 for l-l), proved by the tool;
    checked here with the angle and the three distances computed by hand."""
    m, rem = models["l-l"], remarks["l-l"]
    assert rem.ll is not None
    assert (rem.ll.det_is_d_sin_gamma, rem.ll.sin_gamma_bounded, rem.ll.heron) == (True,) * 3
    assert any("sin(gamma_k)" in c and "proved exactly" in c for c in rem.conditions)
    assert remarks["paper"].ll is None
    i, j, k = m.leaders[0], m.leaders[1], m.follower
    rng = np.random.default_rng(21)
    for st in random_states(m, rng, 12, constrained=False):
        r = st[m.r]
        xk, yk, thk = (st[s] for s in k.q)
        castor = np.array([xk + r * math.cos(thk), yk + r * math.sin(thk)])
        ci = np.array([st[i.q[0]], st[i.q[1]]])
        cj = np.array([st[j.q[0]], st[j.q[1]]])
        ai = math.atan2(*(ci - castor)[::-1])
        aj = math.atan2(*(cj - castor)[::-1])
        sin_gamma = math.sin(aj - ai)  # the angle from e_ik to e_jk at the castor
        assert np.linalg.det(_G_at(m, st)) == pytest.approx(r * sin_gamma, rel=1e-10)
        l_ik, l_jk, l_ij = (np.linalg.norm(v) for v in (ci - castor, cj - castor, ci - cj))
        heron = (l_ij**2 - (l_ik - l_jk) ** 2) * ((l_ik + l_jk) ** 2 - l_ij**2)
        assert 4 * l_ik**2 * l_jk**2 * sin_gamma**2 == pytest.approx(heron, rel=1e-9, abs=1e-12)


def test_the_l_l_prover_rejects_a_wrong_determinant(models, remarks):
    """The identity check can fail: det G = r / l_ik (the l-psi formula) is refused."""
    m = models["l-l"]
    canon = CanonicalForm.for_model(m)
    (exi, eyi, li), (exj, eyj, lj) = canon.separations
    det = canon.closed_form(m.G.det())
    assert canon.is_zero(det - m.d * (exi * eyj - eyi * exj) / (li * lj))
    assert not canon.is_zero(det - m.d / li)
    assert not canon.is_zero(det - m.d * (exi * eyj + eyi * exj) / (li * lj))


@pytest.mark.parametrize("name", ["paper", "l-l", "kinematic"])
def test_G_inverse_times_G_is_identity(models, remarks, name):
    m, rem = models[name], remarks[name]
    assert rem.inverse_verified is True
    syms = model_symbols(m)
    assert rem.G_inv.free_symbols <= set(syms)
    g_inv = sp.lambdify(syms, rem.G_inv, "numpy")
    rng = np.random.default_rng(10)
    for st in random_states(m, rng, 10, constrained=False):
        Gi = np.array(g_inv(*(st[s] for s in syms)), dtype=float)
        assert np.abs(Gi @ _G_at(m, st) - np.eye(2)).max() < 1e-10


def test_kinematic_G_L_P_equal_second_order(models):
    """The input channel and the disturbance channel are the same for eq. (1) and eq. (3).

    The second-order P is evaluated with random (slipping) rates: it must not
    depend on them.
    """
    kin, sec = models["kinematic"], models["paper"]
    rng = np.random.default_rng(12)
    for st in random_states(sec, rng, 10, constrained=False):
        for a, b in [(kin.G, sec.G), (kin.L[0], sec.L[0]), (kin.P, sec.P)]:
            for e_kin, e_sec in zip(a, b, strict=True):
                assert derived_value(e_kin, kin, st) == pytest.approx(
                    derived_value(e_sec, sec, st), rel=1e-10, abs=1e-12
                )


# --- initial states of §4 ----------------------------------------------------------------

PI = math.pi
S05 = math.sqrt(0.5)
# (scenario, follower): (castor [l, psi], centre [l, psi], matching conventions), by hand.
# §4.1: leader (0.5, 0, pi/2). F2 (0.8, -0.4, 0): centre e = (-0.3, 0.4), l = 0.5,
# psi = pi + (pi - atan(4/3)) - pi/2 = -pi/2 - atan(4/3) (mod 2 pi); castor (0.85, -0.4),
# e = (-0.35, 0.4). F3 (1, 0.5, pi): centre e = (-0.5, -0.5), psi = -pi/4; castor (0.95, 0.5).
# §4.2 sine: leader at the origin, heading 0: psi = pi + atan2(e_y, e_x).
# §4.3: followers on the y axis, castor 0.05 ahead in x: psi = +-atan(y / 0.05).
BOTH = ("centre", "centre-arctan")
_C = 0.05 * math.sqrt(0.5)  # castor displacement per axis at heading 3pi/4 or pi/4
HAND = {
    ("line-circle", 2): (
        (math.hypot(0.35, 0.4), -PI / 2 - math.atan(0.4 / 0.35)),
        (0.5, -PI / 2 - math.atan(4 / 3)),
        (),
    ),
    ("line-circle", 3): (
        (math.hypot(0.45, 0.5), math.atan(0.5 / 0.45) - PI / 2),
        (S05, -PI / 4),
        ("centre-arctan",),
    ),
    ("line-sine", 2): (
        (math.sqrt(2) * (1 - _C), -PI / 4),
        (math.sqrt(2), -PI / 4),
        ("centre-arctan",),
    ),
    ("line-sine", 3): (
        (math.hypot(1 - _C, 1 + _C), PI - math.atan((1 + _C) / (1 - _C))),
        (math.sqrt(2), 3 * PI / 4),
        (),
    ),
    ("pentagon-line", 2): ((math.hypot(0.05, 0.3), math.atan(6)), (0.3, PI / 2), BOTH),
    ("pentagon-line", 3): ((math.hypot(0.05, 0.6), math.atan(12)), (0.6, PI / 2), BOTH),
    ("pentagon-line", 4): ((math.hypot(0.05, 0.3), -math.atan(6)), (0.3, -PI / 2), BOTH),
    ("pentagon-line", 5): ((math.hypot(0.05, 0.6), -math.atan(12)), (0.6, -PI / 2), BOTH),
}
HAND[("triangle-circle", 2)] = HAND[("line-circle", 2)]  # §4.2: poses unchanged from §4.1
HAND[("triangle-circle", 3)] = HAND[("line-circle", 3)]


def _same_angle(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2 * PI)) < 1e-12


def test_initial_state_table_against_hand_computation():
    checks = check_all()
    assert len(checks) == 10
    assert {(c.scenario, c.follower) for c in checks} == set(HAND)
    for c in checks:
        castor, centre, matches = HAND[(c.scenario, c.follower)]
        tag = f"{c.scenario} follower {c.follower}"
        assert c.computed_castor[0] == pytest.approx(castor[0], abs=1e-12), tag
        assert _same_angle(c.computed_castor[1], castor[1]), tag
        assert c.computed_centre[0] == pytest.approx(centre[0], abs=1e-12), tag
        assert _same_angle(c.computed_centre[1], centre[1]), tag
        assert tuple(c.matches) == matches, tag
        # angles are reported wrapped to (-pi, pi]
        for a in (c.computed_castor[1], c.computed_centre[1]):
            assert -PI < a <= PI


def test_printed_initial_states_are_the_papers_numbers():
    """The transcription of §4 (poses and printed x^0) against the paper's text."""
    by_key = {(p.scenario, p.follower): p for p in paper.PRINTED_INITIAL_STATES}
    p = by_key[("line-circle", 2)]
    assert p.leader_pose == pytest.approx((0.5, 0.0, PI / 2))
    assert p.follower_pose == pytest.approx((0.8, -0.4, 0.0))
    assert p.printed == pytest.approx((0.5, 0.8 * PI))
    p = by_key[("line-circle", 3)]
    assert p.follower_pose == pytest.approx((1.0, 0.5, PI)) and p.printed == pytest.approx(
        (0.707, 0.75 * PI)
    )
    p = by_key[("line-sine", 3)]
    assert p.follower_pose == pytest.approx((-1.0, 1.0, PI / 4))
    assert p.printed == pytest.approx((math.sqrt(2), -PI / 4))
    p = by_key[("pentagon-line", 5)]
    assert p.follower_pose == pytest.approx((0.0, -0.6, 0.0))
    assert p.printed == pytest.approx((0.6, -PI / 2))
    assert paper.ROBOT_RADIUS == 0.05

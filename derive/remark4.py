"""Remark 4: the determinant of G, when G is invertible, and G^{-1} in closed form.

The paper states ``det(G_ik) = r / l_ik < 1`` because ``l_ik`` (leader centre
to follower castor) "is always larger than r". The derivation gives
``det(G) = d / l_ik`` for the l-psi scheme with castor offset ``d``: G is
invertible exactly when ``d != 0`` (``l_ik > 0`` wherever psi is defined);
``det < 1`` needs ``l_ik > d``. With ``d = r`` and the paper's first ideal
condition (no collisions: centres at least ``2r`` apart), the castor, which
lies on the follower's rim, is at least ``r`` from the leader's centre, so
``det <= 1``, with equality when the robots touch.

For Desai's l-l scheme (two reference robots ``i``, ``j``) the derivation gives,
proved exactly over the model's configuration space (:func:`ll_invertibility`),

    det(G) = d (e_ik x e_jk) / (l_ik l_jk) = d sin(gamma_k),

with ``e_mk`` the separation from the follower's castor to robot ``m``'s centre and
``gamma_k`` the angle between the two at the castor; so ``|det G| <= d`` and G is
singular exactly where the castor is collinear with the two centres
(``sin gamma_k = 0``), or ``d = 0``. With ``l_ij`` the distance of the two centres,
Heron's identity

    4 l_ik^2 l_jk^2 sin^2(gamma_k) = (l_ij^2 - (l_ik - l_jk)^2) ((l_ik + l_jk)^2 - l_ij^2)

(also proved) says when a desired pair ``(l_ik^d, l_jk^d)`` is regular: exactly when the
strict triangle inequality ``|l_ik^d - l_jk^d| < l_ij < l_ik^d + l_jk^d`` holds. The
runtime stops a run when ``|sin gamma_k|`` falls below a bound (``runtime/control/ll_scheme.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.formation import FormationModel
from derive.identity import CanonicalForm, to_state


@dataclass(frozen=True)
class Remark4:
    """det(G) and G^{-1} of one model, with the conditions for invertibility."""

    det_G: sp.Expr  # closed form in canonical variables (l_i, e_x*, c_*, s_*)
    det_G_state: sp.Expr  # the same over the poses
    G_inv: sp.Matrix  # closed form over the poses
    singular_everywhere: bool
    paper_claim_holds: bool  # det(G) == r / l_ik identically (l-psi only)
    conditions: tuple[str, ...]
    inverse_verified: bool  # G_inv * G == I proved exactly
    ll: LLInvertibility | None = None  # the l-l scheme's identities (None for l-psi)


@dataclass(frozen=True)
class LLInvertibility:
    """The identities behind the l-l scheme's singular set, each proved exactly."""

    det_is_d_sin_gamma: bool  # det G == d (e_ik x e_jk) / (l_ik l_jk)
    sin_gamma_bounded: bool  # l_ik^2 l_jk^2 - (e_ik x e_jk)^2 == (e_ik . e_jk)^2 >= 0
    heron: bool  # 4 l_ik^2 l_jk^2 sin^2 gamma == (l_ij^2 - (l_ik-l_jk)^2)((l_ik+l_jk)^2 - l_ij^2)


def ll_invertibility(canon: CanonicalForm, det: sp.Expr, d: sp.Expr) -> LLInvertibility:
    """Prove the three identities of the l-l scheme's det G (module docstring)."""
    (exi, eyi, li), (exj, eyj, lj) = canon.separations
    cross = exi * eyj - eyi * exj
    dot = exi * exj + eyi * eyj
    lij2 = (exi - exj) ** 2 + (eyi - eyj) ** 2
    heron_rhs = (lij2 - (li - lj) ** 2) * ((li + lj) ** 2 - lij2)
    return LLInvertibility(
        det_is_d_sin_gamma=canon.is_zero(det - d * cross / (li * lj)),
        sin_gamma_bounded=canon.is_zero(li**2 * lj**2 - cross**2 - dot**2),
        heron=canon.is_zero(4 * cross**2 - heron_rhs),
    )


def analyse(model: FormationModel) -> Remark4:
    """Derive det(G) in closed form and G^{-1} = adj(G) / det(G) (Remark 4)."""
    canon = CanonicalForm.for_model(model)
    det = canon.closed_form(model.G.det())
    singular = det == 0
    det_state = to_state(canon, det)
    if singular:
        G_inv = sp.Matrix([[sp.nan, sp.nan], [sp.nan, sp.nan]])
        verified = False
    else:
        G_inv = (model.G.adjugate() / det_state).applyfunc(lambda e: sp.expand(e, deep=False))
        check = G_inv * model.G - sp.eye(2)
        verified = all(canon.is_zero(e) for e in check)

    conditions: list[str] = []
    claim = False
    ll = None
    if model.spec.scheme == "l-psi":
        l_i = canon.separations[0][2]
        claim = canon.is_zero(det - model.r / l_i) if not singular else False
        if singular:
            conditions.append(
                "castor offset is 0: det(G) = 0 for every state, G is singular and no "
                "controller of the form (20) exists (the follower's angular acceleration "
                "beta_k does not enter l_ik, psi_ik)"
            )
        else:
            d = "r" if model.d == model.r else f"{float(model.d):g} m"
            conditions.append(f"det(G) = {d}/l_ik: G is invertible for every l_ik > 0")
            conditions.append(f"det(G) < 1 if and only if l_ik > {d}")
            if model.d == model.r:
                conditions.append(
                    "no collisions (centres at least 2r apart) give l_ik >= r for castor "
                    "offset r, so det(G) <= 1 with equality when the robots touch"
                )
            if not claim:
                conditions.append(
                    "the paper's det(G) = r/l_ik does not hold for this castor offset"
                )
    else:
        if singular:
            conditions.append("castor offset is 0: det(G) = 0 for every state, G is singular")
        else:
            ll = ll_invertibility(canon, det, model.d)
            d = "r" if model.d == model.r else f"{float(model.d):g} m"
            if ll.det_is_d_sin_gamma:
                conditions.append(
                    f"det(G) = {d} (e_ik x e_jk)/(l_ik l_jk) = {d} sin(gamma_k), gamma_k the "
                    "angle at the follower's castor between the directions to the centres of "
                    "robots i and j (proved exactly)"
                )
            if ll.sin_gamma_bounded:
                conditions.append(
                    f"|det(G)| <= {d}, since l_ik^2 l_jk^2 - (e_ik x e_jk)^2 = (e_ik . e_jk)^2 "
                    "(proved exactly)"
                )
            if ll.det_is_d_sin_gamma:
                conditions.append(
                    "G is singular exactly when the follower's castor is collinear with the "
                    "two reference robots' centres (sin gamma_k = 0)"
                )
            if ll.heron:
                conditions.append(
                    "4 l_ik^2 l_jk^2 sin^2(gamma_k) = (l_ij^2 - (l_ik - l_jk)^2) "
                    "((l_ik + l_jk)^2 - l_ij^2), l_ij the distance of the two centres "
                    "(proved exactly): desired distances (l_ik^d, l_jk^d) are regular exactly "
                    "when |l_ik^d - l_jk^d| < l_ij < l_ik^d + l_jk^d (a strict triangle)"
                )
            conditions.append(
                "a simulation stops where |sin gamma_k| falls below its bound "
                "(runtime/control/ll_scheme.py, SIN_GAMMA_MIN)"
            )
            conditions.append("the paper's det(G) = r/l_ik does not apply to the l-l scheme")
    return Remark4(
        det_G=det,
        det_G_state=det_state,
        G_inv=G_inv,
        singular_everywhere=bool(singular),
        paper_claim_holds=bool(claim),
        conditions=tuple(conditions),
        inverse_verified=verified,
        ll=ll,
    )


def det_display(model: FormationModel, rem: Remark4) -> str:
    """det(G) as text over the paper's variables (``l_ik``, ``l_jk``)."""
    canon = CanonicalForm.for_model(model)
    names = {"i": sp.Symbol("l_ik", positive=True), "j": sp.Symbol("l_jk", positive=True)}
    pairs = zip(canon.separations, model.leaders, strict=True)
    rename = {sep[2]: names[m.label] for sep, m in pairs}
    return str(rem.det_G.xreplace(rename))

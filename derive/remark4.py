"""Remark 4: the determinant of G, when G is invertible, and G^{-1} in closed form.

The paper states ``det(G_ik) = r / l_ik < 1`` because ``l_ik`` (leader centre
to follower castor) "is always larger than r". The derivation gives
``det(G) = d / l_ik`` for the l-psi scheme with castor offset ``d``: G is
invertible exactly when ``d != 0`` (``l_ik > 0`` wherever psi is defined);
``det < 1`` needs ``l_ik > d``. With ``d = r`` and the paper's first ideal
condition (no collisions: centres at least ``2r`` apart), the castor, which
lies on the follower's rim, is at least ``r`` from the leader's centre, so
``det <= 1``, with equality when the robots touch.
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
            conditions.append(
                "G is singular exactly when the follower's castor is collinear with the "
                "two reference robots' centres (e_ik x e_jk = 0), or the castor offset is 0"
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
    )


def det_display(model: FormationModel, rem: Remark4) -> str:
    """det(G) as text over the paper's variables (``l_ik``, ``l_jk``)."""
    canon = CanonicalForm.for_model(model)
    names = {"i": sp.Symbol("l_ik", positive=True), "j": sp.Symbol("l_jk", positive=True)}
    pairs = zip(canon.separations, model.leaders, strict=True)
    rename = {sep[2]: names[m.label] for sep, m in pairs}
    return str(rem.det_G.xreplace(rename))

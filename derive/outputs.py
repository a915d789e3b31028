"""Formation outputs defined by geometry: eq. (4)-(6) (l-psi) and the l-l scheme.

The follower k is measured at its castor point ``p_bar_k = p_k + d [cos, sin](theta_k)``
(eq. 4, ``d`` the castor offset, ``r`` in the paper). With ``e = p_i - p_bar_k``:

- l-psi: ``l_ik = |e|`` (4), ``psi_ik = pi + zeta_ik - theta_i`` (5) with
  ``zeta_ik = atan2(e_y, e_x)`` (6). The paper prints ``arctan(e_y/e_x)``, which
  only knows the half plane ``e_x > 0``: it is off by pi whenever the leader
  is behind the castor in x (e_x < 0) and undefined at ``e_x = 0``; ``atan2``
  gives the angle of the vector ``e`` in all four quadrants.
- l-l: ``T = [l_ik, l_jk]``, the distances from the centres of the two
  reference robots i and j to the follower's castor.

The derivation in :mod:`derive.formation` is generic over this map.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.robot import Robot


@dataclass(frozen=True)
class OutputMap:
    """The outputs ``T_ik`` as functions of the poses, with names for code and docs."""

    names: tuple[str, ...]
    exprs: sp.Matrix
    latex: tuple[str, ...]
    angle_rows: tuple[int, ...]  # rows that are angles (wrapped in generated code)


def castor_point(k: Robot, d: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """``(x_bar_k, y_bar_k)`` of eq. (4)."""
    return k.q[0] + d * sp.cos(k.theta), k.q[1] + d * sp.sin(k.theta)


def separation(i: Robot, k: Robot, d: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """``e = p_i - p_bar_k``: from the follower's castor to the leader's centre."""
    xb, yb = castor_point(k, d)
    return i.q[0] - xb, i.q[1] - yb


def l_psi(i: Robot, k: Robot, d: sp.Expr) -> OutputMap:
    """Eq. (4)-(6) with ``atan2`` for (6)."""
    ex, ey = separation(i, k, d)
    l_ik = sp.sqrt(ex**2 + ey**2)
    psi_ik = sp.pi + sp.atan2(ey, ex) - i.theta
    return OutputMap(
        names=("l", "psi"),
        exprs=sp.Matrix([l_ik, psi_ik]),
        latex=(r"l_{ik}", r"\psi_{ik}"),
        angle_rows=(1,),
    )


def l_l(i: Robot, j: Robot, k: Robot, d: sp.Expr) -> OutputMap:
    """Desai's l-l scheme: distances from robots i and j to the follower's castor."""
    exi, eyi = separation(i, k, d)
    exj, eyj = separation(j, k, d)
    return OutputMap(
        names=("l_ik", "l_jk"),
        exprs=sp.Matrix([sp.sqrt(exi**2 + eyi**2), sp.sqrt(exj**2 + eyj**2)]),
        latex=(r"l_{ik}", r"l_{jk}"),
        angle_rows=(),
    )

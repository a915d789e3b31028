"""Desai's l-l scheme in the runtime: the fuzzy memberships of its FIS and its singular set.

A follower ``k`` with two reference robots ``i``, ``j`` (``leader = [i, j]`` in a
scenario) keeps the distances ``x = [l_ik, l_jk]`` from its front castor to their centres
at ``x^d = [l_ik^d, l_jk^d]`` (``desired``). The SMC and adaptive fuzzy law of eq. 16-21
apply unchanged to these outputs with the l-l model's G^{-1} and relative state
(:mod:`runtime.control.law`); the FIS inputs are ``[l_ik, l_jk, dl_ik, dl_jk]``.

Fuzzy memberships (:data:`LL_CENTRES`, :data:`LL_WIDTHS`). The paper's centres
(``0, +-pi/4, +-pi/2``) suit an angle; for distances and their rates the defaults are
five levels over ``0 .. 1.5 m`` for ``l_ik``, ``l_jk`` (the formations of §4 keep
robots 0.1-1.5 m apart) and over ``-1 .. 1 m/s`` for the rates, each width
``spacing / sqrt(2)`` (the paper's ratio: ``sqrt(2) pi / 8`` over ``pi / 4``). They are
overridden by the sub-table ``[fuzzy.l-l]`` of a scenario (keys ``centres``, ``widths``, as
``[fuzzy]``); it must keep the number of levels of ``[fuzzy]`` (the team's ``Theta`` has
one rule count).

Singular set (Remark 4 for l-l, derived in ``derive/remark4.py``): ``det G = d sin
gamma_k`` with ``sin gamma_k = (e_ik x e_jk) / (l_ik l_jk)``, ``e_mk`` the separation
from the castor to robot ``m``'s centre. A run stops at the first period where
``|sin gamma_k| < SIN_GAMMA_MIN`` (G^{-1} grows as ``1 / (d sin gamma_k)``).
"""

from __future__ import annotations

import math

import numpy as np

from runtime.base.config import Table
from runtime.control.fuzzy import FuzzyConfig

#: Names of the l-l FIS inputs, in order.
LL_INPUT_NAMES: tuple[str, ...] = ("l_ik", "l_jk", "dl_ik", "dl_jk")
#: The smallest ``|sin gamma_k|`` (``|det G| / d``) a run accepts: about 2.9 degrees from
#: collinear, where ``||G^{-1}||`` is about 20 / d.
SIN_GAMMA_MIN: float = 0.05
_DIST = (0.0, 0.375, 0.75, 1.125, 1.5)
_RATE = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: Default centres of the five levels of every l-l FIS input (m, m, m/s, m/s).
LL_CENTRES: tuple[tuple[float, ...], ...] = (_DIST, _DIST, _RATE, _RATE)
#: Default widths: the spacing of the centres over sqrt(2), the paper's ratio.
LL_WIDTHS: tuple[tuple[float, ...], ...] = tuple(
    tuple((row[1] - row[0]) / math.sqrt(2.0) for _ in row) for row in LL_CENTRES
)
#: The key of the l-l memberships inside a scenario's ``[fuzzy]`` table.
FUZZY_KEY = "l-l"


def ll_fuzzy_defaults() -> FuzzyConfig:
    """The default memberships of the l-l FIS (module docstring)."""
    return FuzzyConfig(centres=LL_CENTRES, widths=LL_WIDTHS)


def _spacing(row: tuple[float, ...]) -> float:
    return row[1] - row[0] if len(row) > 1 else 0.5


def default_ll_centres(levels: int) -> tuple[tuple[float, ...], ...]:
    """The default centres for ``levels`` levels per input: :data:`LL_CENTRES` for five,
    else as many evenly over ``0 .. 1.5 m`` and ``-1 .. 1 m/s`` (one level: the middle)."""
    if levels == len(_DIST):
        return LL_CENTRES
    dist: tuple[float, ...]
    rate: tuple[float, ...]
    if levels == 1:
        dist, rate = (0.75,), (0.0,)
    else:
        dist = tuple(float(x) for x in np.linspace(0.0, 1.5, levels))
        rate = tuple(float(x) for x in np.linspace(-1.0, 1.0, levels))
    return (dist, dist, rate, rate)


def ll_fuzzy_from_mapping(data: object, *, source: object, prefix: str, levels: int) -> FuzzyConfig:
    """The l-l memberships from the table ``[fuzzy.l-l]`` (keys ``centres``: a list of K
    numbers for every input or one list per input; ``widths``: a number, a list of K or one
    list per input), ``levels`` the K the team's other FIS uses."""
    t = Table(data, source, prefix, allowed=("centres", "widths"), pi_multiples=True)
    what = f" (one per input {LL_INPUT_NAMES})"
    centres = t.rows("centres", len(LL_INPUT_NAMES), default_ll_centres(levels), what=what)
    k = len(centres[0])
    if k != levels:
        raise t.error("centres", f"needs {levels} levels per input, as [fuzzy], got {k}")
    if "widths" not in t:
        widths = tuple(tuple(_spacing(row) / math.sqrt(2.0) for _ in row) for row in centres)
        if any(w <= 0 for row in widths for w in row):
            raise t.error("widths", "required when the centres are not increasing")
    elif isinstance(t.raw("widths"), int | float) and not isinstance(t.raw("widths"), bool):
        widths = (t.vector("widths", k, broadcast=True, above=0.0),) * len(LL_INPUT_NAMES)
    else:
        widths = t.rows("widths", len(LL_INPUT_NAMES), what=f"{what} or one number", above=0.0)
    try:
        return FuzzyConfig(centres=centres, widths=widths)
    except ValueError as exc:
        raise t.error(None, str(exc)) from None


def sin_gamma(
    q_i: np.ndarray, q_j: np.ndarray, q_k: np.ndarray, castor_offset: float
) -> np.ndarray:
    """``sin gamma_k = (e_ik x e_jk) / (l_ik l_jk)`` of poses ``(3, ...)`` (module docstring),
    the castor at ``castor_offset`` ahead of ``k``'s centre."""
    xb = q_k[0] + castor_offset * np.cos(q_k[2])
    yb = q_k[1] + castor_offset * np.sin(q_k[2])
    exi, eyi = q_i[0] - xb, q_i[1] - yb
    exj, eyj = q_j[0] - xb, q_j[1] - yb
    return (exi * eyj - eyi * exj) / (np.hypot(exi, eyi) * np.hypot(exj, eyj))

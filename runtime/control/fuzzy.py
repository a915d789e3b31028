"""Fuzzy compensator: the fuzzy basis functions and the FIS output (paper eq. 11-13).

Glossary (paper symbols):

- ``a``      FIS input, ``a = [l, psi_a, dl, dpsi]`` (eq. 13 text: the follower's
  relative state and its rate), shape ``(4,)`` or batched ``(N, 4)``; ``psi_a`` is
  ``psi`` on the branch around ``psi^d`` (:func:`fis_psi`, ``psi_input``).
- ``mu``     Gaussian membership of one input in one linguistic level (eq. 12):
  ``mu = exp(-(a_p - c_p)^2 / (2 o_p^2))``, centre ``c_p``, width ``o_p``.
- ``xi``     fuzzy basis function vector (eq. 11), one entry per rule, sums to 1.
- ``Theta``  parameter matrix ``M x 2`` (eq. 11, 13); column ``q`` is ``Theta_q``.
- ``d_hat``  FIS output, the estimate of the uncertainty ``d`` of eq. 8:
  ``d_hat = Theta^T xi`` (eq. 13).

Rules. With ``m = 4`` inputs and ``K = 5`` levels (NB, NS, ZO, PS, PB) per
input the rule base is the full grid, ``M = K^m = 625`` rules (eq. 9-10). Rule
``l`` is the tuple of levels ``(i_1, i_2, i_3, i_4)`` with the **first input
slowest**: ``l = ((i_1 K + i_2) K + i_3) K + i_4`` (0-based), i.e. the order of
``itertools.product(range(K), repeat=4)`` and of C-order ``reshape``.

Separable evaluation. With product inference and centre-average
defuzzification (singleton fuzzifier),
``xi_l = prod_p mu_p[i_p] / sum_l prod_p mu_p[i_p]``. The denominator factorises,
``sum_l prod_p mu_p[i_p] = prod_p sum_i mu_p[i]``, so
``xi = kron(n_1, n_2, n_3, n_4)`` with ``n_p = mu_p / sum(mu_p)`` the
per-input normalised memberships. That is what is computed here: ``4 x 5``
exponentials and a Kronecker product instead of 625 products of 4. For an input whose
centres are equally spaced with one width (the paper's, :func:`equal_spacing`) two
exponentials give all five (:func:`_spaced_exponentials`, equal up to rounding).

Numerics. ``n_p`` is evaluated as a softmax of the Gaussian exponents with
the largest exponent subtracted first; this is exactly ``mu / sum(mu)``
mathematically, but stays finite when every ``mu`` underflows (an input far
outside the centres, e.g. ``|a_p| > 40``), where the naive quotient is 0/0.
Far outside, ``n_p`` saturates to the nearest outer level.

The psi input. The paper does not say how psi enters the FIS. ``psi`` of eq. (6) is
an atan2, wrapped to ``(-pi, pi]``; a follower whose ``psi^d`` is near ``pi``
(pentagon-line's third) crosses the wrap again and again, and a wrapped input jumps
from the PB to the NB level each time. ``psi_input = "continuous"`` (the default,
:func:`fis_psi`) feeds ``psi - 2 pi n``, ``n = ceil((psi - psi^d - pi) / (2 pi))``: psi
moved by whole turns onto ``(psi^d - pi, psi^d + pi]``, equal to ``psi^d + wrap(psi -
psi^d)`` up to rounding and to ``psi`` itself (``n = 0``, bit for bit) while
``|psi - psi^d| <= pi``. ``psi_input = "wrapped"`` feeds the wrapped ``psi``.

The controller never needs ``xi`` itself: :func:`basis_parts_sx` gives its two
factors ``xi = kron(head, n_m)``, ``head = kron(n_1, ..., n_{m-1})``, as CasADi SX,
and the controller contracts ``Theta`` with them in turn
(:func:`runtime.control.sliding_mode.controller_step_function`, exported to C).
``tests/oracles/fuzzy.py`` computes ``xi`` again in NumPy; ``tests/runtime/test_fuzzy.py``
holds that oracle to a direct 625-rule evaluation and these factors to it (1e-12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from runtime.base.angles import TWO_PI, Symbolic
from runtime.base.config import Table

#: Paper §4: centres of the five levels NB, NS, ZO, PS, PB of every input.
PAPER_CENTRES: tuple[float, ...] = (-math.pi / 2, -math.pi / 4, 0.0, math.pi / 4, math.pi / 2)
#: Paper §4: "All the widths in (12) are set by sqrt(2) pi / 8".
PAPER_WIDTH: float = math.sqrt(2.0) * math.pi / 8.0
#: Names of the FIS inputs, in order (eq. 13 text).
INPUT_NAMES: tuple[str, ...] = ("l", "psi", "dl", "dpsi")
#: How psi enters the FIS (``FuzzyConfig.psi_input``, :func:`fis_psi`).
PSI_INPUTS: tuple[str, ...] = ("continuous", "wrapped")
#: Names of the linguistic levels for five levels.
LEVEL_NAMES: tuple[str, ...] = ("NB", "NS", "ZO", "PS", "PB")


def _default_centres() -> tuple[tuple[float, ...], ...]:
    return tuple(PAPER_CENTRES for _ in INPUT_NAMES)


def _default_widths() -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(PAPER_WIDTH for _ in PAPER_CENTRES) for _ in INPUT_NAMES)


@dataclass(frozen=True)
class FuzzyConfig:
    """Membership functions of the FIS (eq. 12): one row of centres/widths per input.

    ``centres[p][j]`` and ``widths[p][j]`` are ``c`` and ``o`` of level ``j`` of
    input ``p``. Every input has the same number ``K`` of levels; the rule count
    is ``K ** n_inputs`` (625 for the paper). Defaults are the paper's §4 values.
    ``psi_input`` (:data:`PSI_INPUTS`) is how psi enters the FIS (:func:`fis_psi`).
    """

    centres: tuple[tuple[float, ...], ...] = field(default_factory=_default_centres)
    widths: tuple[tuple[float, ...], ...] = field(default_factory=_default_widths)
    psi_input: str = "continuous"
    truncate: int | None = None

    def __post_init__(self) -> None:
        if self.psi_input not in PSI_INPUTS:
            raise ValueError(f"psi_input {self.psi_input!r} is not one of {', '.join(PSI_INPUTS)}")
        c = np.asarray(self.centres, dtype=float)
        if self.truncate is not None and not (
            isinstance(self.truncate, int) and 1 <= self.truncate <= max(c.shape[-1], 1)
        ):
            raise ValueError(
                f"truncate must be a whole number of levels from 1 to {c.shape[-1]}, "
                f"got {self.truncate!r}"
            )
        o = np.asarray(self.widths, dtype=float)
        if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] < 1:
            raise ValueError(f"centres must be a non-empty (inputs x levels) table, got {c.shape}")
        if o.shape != c.shape:
            raise ValueError(f"widths shape {o.shape} differs from centres shape {c.shape}")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(o))):
            raise ValueError("centres and widths must be finite")
        if np.any(o <= 0.0):
            raise ValueError("widths must be > 0")
        tiny = float(np.finfo(float).tiny)  # fsmc_init's isnormal on o and on 2 o^2 (eq. 12)
        with np.errstate(over="ignore"):
            den = 2.0 * (o * o)
        if np.any(o < tiny) or not np.all((den >= tiny) & np.isfinite(den)):
            raise ValueError(
                f"widths must be normal numbers whose 2 o^2 is normal too ({tiny!r} <= 2 o^2 < inf)"
            )

    @property
    def n_inputs(self) -> int:
        """Number of FIS inputs ``m`` (4 for the paper)."""
        return len(self.centres)

    @property
    def n_levels(self) -> int:
        """Levels per input ``K`` (5 for the paper)."""
        return len(self.centres[0])

    @property
    def n_rules(self) -> int:
        """Rule count ``M = K ** m`` (625 for the paper): the size of ``Theta``."""
        return self.n_levels**self.n_inputs

    @property
    def n_kept(self) -> int:
        """Levels kept per input at each step (:func:`kept_window`): ``truncate``, or ``K``."""
        return self.truncate if self.truncate is not None else self.n_levels

    @property
    def truncated(self) -> bool:
        """Whether fewer than ``K`` levels per input are kept (``n_kept < K``)."""
        return self.n_kept < self.n_levels

    @property
    def n_active(self) -> int:
        """Rules evaluated and adapted at each step, ``n_kept ** m`` (625, 81 or 16)."""
        return self.n_kept**self.n_inputs

    def centre_array(self) -> np.ndarray:
        """Centres as a float array ``(m, K)``."""
        return np.asarray(self.centres, dtype=float)

    def width_array(self) -> np.ndarray:
        """Widths as a float array ``(m, K)``."""
        return np.asarray(self.widths, dtype=float)

    @classmethod
    def from_mapping(
        cls, data: object, *, source: object = "<mapping>", prefix: str = "fuzzy"
    ) -> FuzzyConfig:
        """Build from a TOML table ``{centres = ..., widths = ..., psi_input = ...}``.

        ``centres``: one list of K numbers (used for every input) or a list of
        ``n_inputs`` such lists. ``widths``: a number (every level of every
        input), a list of K numbers (every input), or a list of lists.
        ``psi_input``: ``"continuous"`` (default) or ``"wrapped"`` (:func:`fis_psi`).
        ``truncate``: the number of levels kept per input at each step (1 to K;
        absent: all K, the paper's full rule base; docs/truncation.md).
        Errors are :class:`InputFileError` naming ``source`` and the dotted key.
        """
        t = Table(
            data,
            source,
            prefix,
            allowed=("centres", "widths", "psi_input", "truncate"),
            pi_multiples=True,
        )
        psi_input = t.choice("psi_input", PSI_INPUTS, "continuous")
        truncate = t.integer("truncate", 0, minimum=1) if "truncate" in t else None
        m = len(INPUT_NAMES)
        what = f" (one per input {INPUT_NAMES})"
        centres = t.rows("centres", m, _default_centres(), what=what)
        k = len(centres[0])
        raw_w = t.raw("widths", PAPER_WIDTH)
        if isinstance(raw_w, int | float) and not isinstance(raw_w, bool):
            widths = (t.vector("widths", k, (PAPER_WIDTH,) * k, broadcast=True, above=0.0),) * m
        else:
            widths = t.rows("widths", m, what=f"{what} or one number", above=0.0)
        if truncate is not None and truncate > k:
            raise t.error("truncate", f"must be at most the {k} levels per input, got {truncate}")
        try:
            return cls(centres=centres, widths=widths, psi_input=psi_input, truncate=truncate)
        except ValueError as exc:
            raise t.error(None, str(exc)) from None


def initial_theta(
    cfg: FuzzyConfig | None = None, n_outputs: int = 2, n: int | None = None
) -> np.ndarray:
    """Zero parameter matrix ``Theta(0)``: ``(M, n_outputs)`` or ``(n, M, n_outputs)``.

    The paper does not state ``Theta(0)``; zero (no prior compensation) is used.
    """
    cfg = cfg or FuzzyConfig()
    shape = (cfg.n_rules, n_outputs) if n is None else (n, cfg.n_rules, n_outputs)
    return np.zeros(shape)


# --------------------------------------------------------------------------- CasADi


def fis_psi(psi: Symbolic, psi_d: Symbolic, cfg: FuzzyConfig | None = None) -> Symbolic:
    """The psi entry of the FIS input (module docstring): for ``"continuous"``,
    ``psi - 2 pi n`` with ``n = ceil((psi - psi^d - pi) / (2 pi))`` (psi on the branch
    ``(psi^d - pi, psi^d + pi]``; ``psi`` itself while ``|psi - psi^d| <= pi``), for
    ``"wrapped"`` ``psi``. The C controller's ``fsmc_fis_psi`` computes the same."""
    cfg = cfg or FuzzyConfig()
    if cfg.psi_input == "wrapped":
        return psi
    n = ca.ceil(((psi - psi_d) - math.pi) / TWO_PI)
    return psi - TWO_PI * n


def basis_parts_sx(a: ca.SX, cfg: FuzzyConfig | None = None) -> tuple[ca.SX, ca.SX]:
    """``xi = kron(head, last)`` (eq. 11) in two factors: ``head = kron(n_1, ..., n_{m-1})``
    (length ``K^(m-1)``, first input slowest) and ``last = n_m`` (length ``K``).

    The controller contracts ``Theta`` with the two factors one after the other
    (:func:`runtime.control.sliding_mode.controller_step_function`), which never forms the
    ``M`` entries of ``xi``; for one input ``head = [1]``.
    """
    cfg = cfg or FuzzyConfig()
    a = ca.SX(a)
    if a.shape != (cfg.n_inputs, 1):
        raise ValueError(f"expected an SX column of length {cfg.n_inputs}, got {a.shape}")
    c = cfg.centre_array()
    o = cfg.width_array()
    parts = []
    for p in range(cfg.n_inputs):
        den = [2.0 * (float(o[p, j]) * float(o[p, j])) for j in range(cfg.n_levels)]
        d = [a[p] - c[p, j] for j in range(cfg.n_levels)]
        z = [-(d[j] * d[j]) / den[j] for j in range(cfg.n_levels)]
        zmax = ca.mmax(ca.vertcat(*z))
        spacing = equal_spacing(cfg, p)
        if spacing is None:
            e = [ca.exp(z_j - zmax) for z_j in z]
        else:
            e = _spaced_exponentials(d, z, zmax, spacing, den[0])
        kept = _kept_sx(z, zmax, cfg.n_kept) if cfg.truncated else None
        if kept is not None:
            e = [ca.if_else(in_j, e_j, 0.0) for in_j, e_j in zip(kept, e, strict=True)]
        total = e[0]
        for e_j in e[1:]:
            total = total + e_j
        if spacing is not None:  # every z_j = -inf: NaN, as exp(z_j - zmax) gives
            total = ca.if_else(zmax > -math.inf, total, math.nan)
        if kept is None:
            parts.append(ca.vertcat(*[e_j / total for e_j in e]))
        else:  # the kept levels renormalised (eq. 11 over the kept rules), the others 0
            n_p = [ca.if_else(in_j, e_j / total, 0.0) for in_j, e_j in zip(kept, e, strict=True)]
            parts.append(ca.vertcat(*n_p))
    head = ca.SX.ones(1, 1) if len(parts) == 1 else parts[0]
    for n_p in parts[1:-1]:
        head = ca.kron(head, n_p)
    return head, parts[-1]


def kept_window(z: np.ndarray, k: int) -> tuple[int, int]:
    """The levels ``lo .. hi`` (``hi - lo + 1 = k``) kept of one input whose membership
    exponents are ``z`` (eq. 12: ``z_j = -(a - c_j)^2 / (2 o_j^2)``): grown from the first
    largest one level at a time, to the lower side when its exponent is at least the upper
    side's (or the upper side is used up), else to the upper side. For memberships that
    fall off away from the largest (one width for all levels, e.g. the paper's) these are
    the ``k`` largest, the ``k`` nearest centres. The C controller's ``fsmc_memberships``
    keeps the same levels."""
    K = len(z)
    top = int(np.argmax(z))
    lo = hi = top
    for _ in range(k - 1):
        if lo > 0 and (hi == K - 1 or z[lo - 1] >= z[hi + 1]):
            lo -= 1
        else:
            hi += 1
    return lo, hi


def _kept_sx(z: list[ca.SX], zmax: ca.SX, k: int) -> list[ca.SX]:
    """Per level, whether :func:`kept_window` keeps it, as SX (the first largest exponent
    ``z_j`` is the top, as the C's strict ``>`` scan)."""
    K = len(z)
    top: ca.SX = ca.SX(K - 1)
    for i in range(K - 2, -1, -1):
        earlier = ca.SX(0)
        for t in range(i):
            earlier = ca.logic_or(earlier, z[t] == zmax)
        top = ca.if_else(ca.logic_and(z[i] == zmax, ca.logic_not(earlier)), i, top)

    def at(idx: ca.SX) -> ca.SX:
        out = ca.SX(0.0)
        for j in range(K):
            out = ca.if_else(idx == j, z[j], out)
        return out

    lo, hi = top, top
    for _ in range(k - 1):
        down = ca.logic_and(lo > 0, ca.logic_or(hi >= K - 1, at(lo - 1) >= at(hi + 1)))
        lo = ca.if_else(down, lo - 1, lo)
        hi = ca.if_else(down, hi, hi + 1)
    return [ca.logic_and(lo <= j, j <= hi) for j in range(K)]


def equal_spacing(cfg: FuzzyConfig, p: int) -> float | None:
    """The spacing ``h != 0`` of input ``p``'s centres when they are equally spaced, ``c_j =
    c_0 + j h`` (every difference ``c_{j+1} - c_j`` equal to ``c_1 - c_0`` in floating point),
    with one width for all levels and ``16 h^2 (2 o^2)`` finite (so the recurrence of
    :func:`basis_parts_sx` cannot overflow); ``None`` otherwise (then every membership is
    its own exponential). The C controller's ``fsmc_init`` makes the same test."""
    c = [float(v) for v in cfg.centres[p]]
    o = [float(v) for v in cfg.widths[p]]
    if len(c) < 2:
        return None
    h = c[1] - c[0]
    den = 2.0 * (o[0] * o[0])
    if h == 0.0:
        return None
    if any(c[j + 1] - c[j] != h for j in range(len(c) - 1)) or any(w != o[0] for w in o):
        return None
    if not math.isfinite(((h * h) * den) * 16.0):
        return None
    return h


def spacing_ratios(h: float, den: float, k: int) -> list[float]:
    """``P_t = Q^(t-1)`` for ``t = 1, ..., k - 1`` (``P[0]`` unused, 1), ``Q = exp(-2 h^2 /
    (2 o^2))``, each ``P_t = P_{t-1} Q``: the membership ``t`` levels away from the largest
    changes by ``r P_t`` from its neighbour (:func:`_spaced_exponentials`). The C
    controller's ``fsmc_init`` forms the same numbers."""
    q = math.exp(-(2.0 * (h * h)) / den)
    ratios = [1.0, 1.0]
    while len(ratios) < k:
        ratios.append(ratios[-1] * q)
    return ratios[:k]


def _spaced_exponentials(
    d: list[ca.SX], z: list[ca.SX], zmax: ca.SX, h: float, den: float
) -> list[ca.SX]:
    """``exp(z_j - zmax)`` of equally spaced centres (``d_j = a - c_j``, ``z_j = -d_j^2 /
    den``) with two exponentials instead of K: at the first largest exponent ``j*``, 1; above
    it ``e_{j*+t} = e_{j*+t-1} (r P_t)``, ``r = exp(min((2 h d_{j*} - h^2) / den, 0))``;
    below ``e_{j*-t} = e_{j*-t+1} (r' P_t)``, ``r' = exp(min(-(2 h d_{j*} + h^2) / den, 0))``
    (:func:`spacing_ratios`; ``mu_{j+1} / mu_j = exp((2 h d_j - h^2) / den)``, eq. 12). Equal
    to the direct exponentials up to rounding; the C controller's ``fsmc_basis`` computes the
    same numbers in the same order."""
    k = len(z)
    ratios = spacing_ratios(h, den, k)
    two_h, hh = 2.0 * h, h * h
    first = []  # first[i]: z_i is the first largest exponent (the C's strict > scan)
    earlier = None
    earlier_but_last = None  # some z_i, i < k - 1, is the largest
    for i in range(k):
        top = z[i] == zmax
        first.append(top if earlier is None else ca.logic_and(top, ca.logic_not(earlier)))
        if i == k - 1:
            earlier_but_last = earlier
        earlier = top if earlier is None else ca.logic_or(earlier, top)
    # the selections as sums of one-hot terms: exactly one of picked[] is 1 (the first
    # largest, or the last level when no exponent is the largest: NaN), every other term is
    # an exact 0 (if_else_zero does not multiply), and x + 0 = x for every selected value but
    # -0 (which only d_star can be, and where it makes no difference)
    assert earlier_but_last is not None  # k >= 2: equal_spacing needs two centres
    picked = [*first[:-1], ca.logic_not(earlier_but_last)]
    d_star = _select(picked, d)
    up: list[ca.SX] = [ca.SX(1.0)]  # up[t] = e_{j*+t}, down[t] = e_{j*-t}
    down: list[ca.SX] = [ca.SX(1.0)]
    # both exponents are <= 0 (mu_{j*} is the largest); min(., 0) keeps r <= 1 when rounding
    # ties z far out (|a| ~ 1e154) and j* is not the nearest centre
    r_up = ca.exp(ca.fmin((two_h * d_star - hh) / den, 0.0))
    r_down = ca.exp(ca.fmin(-(two_h * d_star + hh) / den, 0.0))
    for t in range(1, k):  # each factor r P_t formed anew: CasADi would fold (r Q) Q
        up.append(up[-1] * (r_up * ratios[t]))
        down.append(down[-1] * (r_down * ratios[t]))
    e: list[ca.SX] = []
    for j in range(k):
        e.append(_select(picked, [up[j - i] if j >= i else down[i - j] for i in range(k)]))
    return e


def _select(picked: list[ca.SX], values: list[ca.SX]) -> ca.SX:
    """``values[i]`` of the one ``picked[i]`` that is 1: ``sum_i if_else_zero(picked_i,
    values_i)`` in ascending ``i``."""
    out = ca.if_else(picked[0], values[0], 0.0)
    for p, v in zip(picked[1:], values[1:], strict=True):
        out = out + ca.if_else(p, v, 0.0)
    return out


def basis_parts_function(cfg: FuzzyConfig | None = None) -> ca.Function:
    """``casadi.Function('fuzzy_basis_parts', [a[m]], [head[K^(m-1)], last[K]])``
    built from :func:`basis_parts_sx`, once per process for each configuration (every
    controller variant of a comparison shares it)."""
    cfg = cfg or FuzzyConfig()
    if cfg not in _parts:
        if len(_parts) >= PARTS_KEPT:
            _parts.pop(next(iter(_parts)))
        a = ca.SX.sym("a", cfg.n_inputs)
        head, last = basis_parts_sx(a, cfg)
        _parts[cfg] = ca.Function("fuzzy_basis_parts", [a], [head, last], ["a"], ["head", "last"])
    return _parts[cfg]


#: The basis Functions built in this process (:func:`basis_parts_function`), at most
#: :data:`PARTS_KEPT`.
_parts: dict[FuzzyConfig, ca.Function] = {}
PARTS_KEPT = 16

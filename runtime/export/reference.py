"""``fsmc_step`` in Python: the reference the exported C is compared with, for every
scheme and order.

The checks of :data:`~runtime.fsmc.codes.STEP_CHECKS` in their order (those of the C
arguments aside), as the C runs them for the model's scheme and order (both distances
for ``desired`` and ``too_close`` in the l-l scheme, no rates at order 1, the l-l
singular set ``|sin gamma_k| < SIN_GAMMA_MIN`` with ``g_inv``), then the Python
backend's controller step, :func:`runtime.control.law.follower_step_function` (relative
state eq. 4-6, ``G^{-1}`` eq. 7, sliding surface eq. 16, ``d_hat`` eq. 13, law eq. 20,
adaptive law eq. 21), evaluated in double by CasADi, whose every sum runs in the order
of ``templates/fsmc/controller.c.jinja``.

The arrays are the C's: ``leader`` the reference robots' states one after the other
(``FSMC_N_REFS`` of them, poses only at order 1: :class:`~runtime.fsmc.model.ControllerScheme`),
``follower`` the follower's, ``leader_input`` the reference robots' inputs as received.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

from runtime.control.fuzzy import FuzzyConfig
from runtime.control.law import follower_step_function
from runtime.control.ll_scheme import SIN_GAMMA_MIN
from runtime.control.sliding_mode import ControllerConfig
from runtime.fsmc.codes import CODE, STEP_CHECKS
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import ControllerModel, ControllerScheme


@dataclass(frozen=True)
class StepResult:
    """One step of :func:`fsmc_reference_step`: the code ``fsmc_step`` returns, and on success
    ``u``, ``s``, ``d_hat`` and ``Theta_{n+1}`` (on an error ``theta`` is ``Theta_n``)."""

    code: int
    u: np.ndarray | None
    s: np.ndarray | None
    d_hat: np.ndarray | None
    theta: np.ndarray


@lru_cache(maxsize=16)
def step_function(
    fns: ControllerModel, cfg: ControllerConfig, fz: FuzzyConfig, period: float
) -> ca.Function:
    """:func:`~runtime.control.law.follower_step_function` of the model's functions."""
    return follower_step_function(fns.functions, period, cfg, fz)


class _Step:
    """The quantities of one ``fsmc_step``, each computed when a check first needs it."""

    def __init__(
        self,
        leader: np.ndarray,
        follower: np.ndarray,
        desired: np.ndarray,
        leader_input: np.ndarray,
        theta: np.ndarray,
        defaults: ControllerDefaults,
        fns: ControllerModel,
    ) -> None:
        self.leader, self.follower, self.desired = leader, follower, desired
        self.leader_input = leader_input
        self.theta, self.defaults, self.fns = theta, defaults, fns
        self.r = defaults.radius
        self.scheme: ControllerScheme = fns.scheme

    @cached_property
    def rel(self) -> np.ndarray:
        """``[l, psi, dl, dpsi]`` (eq. 4-6; ``[l_ik, l_jk, ...]`` for l-l, no rates at
        order 1)."""
        return self.fns.relative(self.leader, self.follower, self.r)

    @cached_property
    def g(self) -> np.ndarray:
        """``G^{-1}`` (eq. 7)."""
        return self.fns.g_inv(self.leader, self.follower, self.r)

    @cached_property
    def out(self) -> dict[str, np.ndarray]:
        """``u``, ``s``, ``d_hat``, ``Theta_next`` of the controller step (eq. 13-21)."""
        d, sch = self.defaults, self.scheme
        f = step_function(self.fns, d.controller, d.fuzzy, d.period)
        size, n = sch.state_size, sch.n_refs
        refs = self.leader.reshape(n, size).T
        rates = refs[3:6] if size == 6 else np.zeros((3, n))
        fol_rates = self.follower[3:6] if size == 6 else np.zeros(3)
        res = f(
            refs[0:3],
            rates,
            self.follower[0:3],
            fol_rates,
            self.desired,
            self.theta,
            self.r,
            self.leader_input.reshape(n, 2).T,
        )
        return {
            "u": res[0].full().ravel(),
            "s": res[1].full().ravel(),
            "d_hat": res[2].full().ravel(),
            "Theta_next": res[3].full(),
        }


def _g_inv_bad(st: _Step) -> bool:
    g = st.g
    det = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]  # the C's order (column-major g_inv)
    if not (np.all(np.isfinite(g)) and math.isfinite(det) and det != 0.0):
        return True
    return st.scheme.ll and not (abs(det) * (st.r * SIN_GAMMA_MIN) <= 1.0)


def _theta_bad(st: _Step) -> bool:
    cfg = st.defaults.controller
    inc = np.abs(st.defaults.period * (st.out["s"] / np.asarray(cfg.gamma)))
    amax = np.max(np.abs(st.theta), axis=0)
    return not np.all(amax + inc <= sys.float_info.max / 2)


def _desired_bad(st: _Step) -> bool:
    need = st.desired[: 2 if st.scheme.ll else 1]
    return not (np.all(np.isfinite(st.desired)) and np.all(need > st.r))


#: Check name (:data:`~runtime.fsmc.codes.STEP_CHECKS`) -> "does it fail?", for every
#: check but those of the C arguments.
FAILS: dict[str, Callable[[_Step], bool]] = {
    "inputs": lambda st: (
        not (
            np.all(np.isfinite(st.leader))
            and np.all(np.isfinite(st.follower))
            and np.all(np.isfinite(st.leader_input))
        )
    ),
    "desired": _desired_bad,
    "l": lambda st: not math.isfinite(st.rel[0]),
    "too_close": lambda st: st.rel[0] <= st.r or (st.scheme.ll and st.rel[1] <= st.r),
    "rates": lambda st: not np.all(np.isfinite(st.rel[1:])),
    "g_inv": _g_inv_bad,
    # the basis overflowed: every (a_p - c_p)^2 of an input is inf, so d_hat is NaN
    "basis": lambda st: not np.all(np.isfinite(st.out["d_hat"])),
    "u": lambda st: not np.all(np.isfinite(st.out["u"])),
    "theta": _theta_bad,
}


def fsmc_reference_step(
    leader: np.ndarray,
    follower: np.ndarray,
    desired: np.ndarray,
    theta: np.ndarray,
    defaults: ControllerDefaults,
    fns: ControllerModel,
    leader_input: np.ndarray | None = None,
) -> StepResult:
    """``fsmc_step`` in Python (double), for the model's scheme and order: the checks of
    :data:`~runtime.fsmc.codes.STEP_CHECKS` in order (the first that fails gives its
    code and leaves ``theta``), then the controller step of the Python backend.
    ``leader`` holds the reference robots' states one after the other, ``leader_input``
    their inputs as received (zeros when not given)."""
    sch = fns.scheme
    size, n = sch.state_size, sch.n_refs
    leader = np.asarray(leader, dtype=float).ravel()
    follower = np.asarray(follower, dtype=float).ravel()
    desired = np.asarray(desired, dtype=float).ravel()
    ui = np.zeros(2 * n) if leader_input is None else np.asarray(leader_input, float).ravel()
    shapes = ((n * size,), (size,), (2,), (2 * n,))
    if (leader.shape, follower.shape, desired.shape, ui.shape) != shapes:
        raise ValueError(
            f"leader needs {n * size} entries, follower {size}, desired 2, leader_input {2 * n}"
        )
    theta = np.asarray(theta, dtype=float)
    st = _Step(leader, follower, desired, ui, theta, defaults, fns)
    compensated = defaults.controller.compensated
    with np.errstate(all="ignore"):
        for check in STEP_CHECKS:
            if check.c_only or (check.adaptive and not compensated):
                continue
            if FAILS[check.name](st):
                return StepResult(CODE[check.code].value, None, None, None, theta)
    out = st.out
    return StepResult(0, out["u"], out["s"], out["d_hat"], out["Theta_next"])

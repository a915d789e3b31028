"""``fsmc_step`` in Python: the reference the exported C is compared with.

The checks of :data:`~runtime.fsmc.codes.STEP_CHECKS` in their order (those of the
C arguments aside), then the product's controller step,
:func:`runtime.control.sliding_mode.controller_step_function` (relative state eq. 4-6,
``G^{-1}`` eq. 7, sliding surface eq. 16, ``d_hat`` eq. 13, law eq. 20, adaptive
law eq. 21), evaluated in double by CasADi: the Python simulation backend's step,
whose every sum runs in the order of ``templates/fsmc/controller.c.jinja``.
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
from runtime.control.sliding_mode import ControllerConfig, controller_step_function
from runtime.fsmc.codes import CODE, STEP_CHECKS
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import ControllerModel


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
    """:func:`~runtime.control.sliding_mode.controller_step_function` of the model's functions."""
    return controller_step_function(
        fns.relative_state, fns.G_inv, period, cfg, fz, nominal_d=fns.nominal_d
    )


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

    @cached_property
    def rel(self) -> np.ndarray:
        """``[l, psi, dl, dpsi]`` (eq. 4-6)."""
        return self.fns.relative(self.leader, self.follower, self.r)

    @cached_property
    def g(self) -> np.ndarray:
        """``G^{-1}`` (eq. 7)."""
        return self.fns.g_inv(self.leader, self.follower, self.r)

    @cached_property
    def out(self) -> dict[str, np.ndarray]:
        """``u``, ``s``, ``d_hat``, ``Theta_next`` of the controller step (eq. 13-21)."""
        d = self.defaults
        f = step_function(self.fns, d.controller, d.fuzzy, d.period)
        res = f(
            self.leader[:3],
            self.leader[3:],
            self.follower[:3],
            self.follower[3:],
            self.desired,
            self.theta,
            self.r,
            self.leader_input,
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
    return not (np.all(np.isfinite(g)) and math.isfinite(det) and det != 0.0)


def _theta_bad(st: _Step) -> bool:
    cfg = st.defaults.controller
    inc = np.abs(st.defaults.period * (st.out["s"] / np.asarray(cfg.gamma)))
    amax = np.max(np.abs(st.theta), axis=0)
    return not np.all(amax + inc <= sys.float_info.max / 2)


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
    "desired": lambda st: not (np.all(np.isfinite(st.desired)) and st.desired[0] > st.r),
    "l": lambda st: not math.isfinite(st.rel[0]),
    "too_close": lambda st: st.rel[0] <= st.r,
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
    """``fsmc_step`` in Python (double): the checks of
    :data:`~runtime.fsmc.codes.STEP_CHECKS` in order (the first that fails gives its
    code and leaves ``theta``), then the controller step of the Python backend.
    ``leader_input`` is the leader's input as received (zeros when not given)."""
    leader = np.asarray(leader, dtype=float).ravel()
    follower = np.asarray(follower, dtype=float).ravel()
    desired = np.asarray(desired, dtype=float).ravel()
    ui = np.zeros(2) if leader_input is None else np.asarray(leader_input, dtype=float).ravel()
    if leader.shape != (6,) or follower.shape != (6,) or desired.shape != (2,) or ui.shape != (2,):
        raise ValueError("leader and follower need 6 entries, desired and leader_input 2")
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

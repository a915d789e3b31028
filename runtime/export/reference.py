"""``fsmc_step`` in Python: the reference the exported C is compared with.

The relative state (eq. 4-6) and ``G^{-1}`` (eq. 7) of the CasADi functions,
then :func:`runtime.sliding_mode.controller_step` (sliding surface eq. 16,
``d_hat`` eq. 13, law eq. 20, adaptive law eq. 21), behind the error checks of
the C (:data:`~runtime.fsmc.codes.CODES`).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from runtime.fsmc.codes import CODES
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import ControllerModel
from runtime.sliding_mode import controller_step


@dataclass(frozen=True)
class StepResult:
    """One step of :func:`fsmc_reference_step`: the code ``fsmc_step`` returns, and on success
    ``u``, ``s``, ``d_hat`` and ``Theta_{n+1}`` (on an error ``theta`` is ``Theta_n``)."""

    code: int
    u: np.ndarray | None
    s: np.ndarray | None
    d_hat: np.ndarray | None
    theta: np.ndarray


def fsmc_reference_step(
    leader: np.ndarray,
    follower: np.ndarray,
    desired: np.ndarray,
    theta: np.ndarray,
    defaults: ControllerDefaults,
    fns: ControllerModel,
) -> StepResult:
    """``fsmc_step`` in Python (double): the checks of the C, then
    :func:`runtime.sliding_mode.controller_step` with the relative state and
    ``G^{-1}`` of the CasADi functions. The checks, in the C's order: non-finite
    input; ``l`` not finite (overflow); ``l <= r``; ``psi, dl, dpsi`` not finite;
    ``G^{-1}`` not finite or ``det = 0``; ``d_hat`` not finite (the basis
    overflowed); ``u`` not finite; the update of Theta beyond half the largest
    double."""
    code = CODES
    cfg = defaults.controller
    r = defaults.radius
    values = np.concatenate([np.ravel(leader), np.ravel(follower), np.ravel(desired)])
    if values.shape != (14,):
        raise ValueError("leader and follower need 6 entries, desired 2")

    def fail(name: str) -> StepResult:
        return StepResult(code[name][0], None, None, None, theta)

    if not np.all(np.isfinite(values)):
        return fail("FSMC_ERR_NONFINITE_INPUT")
    leader = np.asarray(leader, dtype=float)
    follower = np.asarray(follower, dtype=float)
    with np.errstate(all="ignore"):
        rel = fns.relative(leader, follower, r)
        if not math.isfinite(rel[0]):
            return fail("FSMC_ERR_OVERFLOW")
        if rel[0] <= r:
            return fail("FSMC_ERR_TOO_CLOSE")
        if not np.all(np.isfinite(rel[1:])):
            return fail("FSMC_ERR_OVERFLOW")
        g = fns.g_inv(leader, follower, r)
        det = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]
        if not (np.all(np.isfinite(g)) and math.isfinite(det) and det != 0.0):
            return fail("FSMC_ERR_SINGULAR")
        out = controller_step(
            rel[:2], rel[2:], np.asarray(desired, float), g, theta, defaults.period, cfg,
            defaults.fuzzy,
        )
        if cfg.compensated and not np.all(np.isfinite(out.d_hat)):
            return fail("FSMC_ERR_OVERFLOW")
        if not np.all(np.isfinite(out.u)):
            return fail("FSMC_ERR_SINGULAR")
        if cfg.compensated:
            inc = np.abs(defaults.period * (out.s / np.asarray(cfg.gamma)))
            amax = np.max(np.abs(theta), axis=0)
            if not np.all(amax + inc <= sys.float_info.max / 2):
                return fail("FSMC_ERR_OVERFLOW")
    return StepResult(0, out.u, out.s, out.d_hat, out.Theta_next)

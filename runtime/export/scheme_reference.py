"""``fsmc_step`` in Python for the l-l scheme and first-order models.

The counterpart of :func:`runtime.export.reference.fsmc_reference_step` for the models
whose controller C takes ``FSMC_N_REFS`` reference robots and (order 1) poses only
(:mod:`runtime.fsmc.scheme_model`): the checks of
:data:`~runtime.fsmc.codes.STEP_CHECKS` in their order, as the C runs them for these
models (both distances for ``desired`` and ``too_close`` in the l-l scheme, no rates at
order 1, the l-l singular set ``|sin gamma_k| < SIN_GAMMA_MIN`` with ``g_inv``), then the
Python backend's step (:func:`runtime.control.law.follower_step_function`).
"""

from __future__ import annotations

import math
import sys
from functools import lru_cache

import casadi as ca
import numpy as np

from runtime.control.fuzzy import FuzzyConfig
from runtime.control.law import follower_step_function
from runtime.control.ll_scheme import SIN_GAMMA_MIN
from runtime.control.sliding_mode import ControllerConfig
from runtime.export.reference import StepResult
from runtime.fsmc.codes import CODE, STEP_CHECKS
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import ControllerModel
from runtime.fsmc.scheme_model import scheme_of
from runtime.model.functions import SchemeFunctions
from runtime.model.loader import load_model


@lru_cache(maxsize=16)
def _step(
    funcs: SchemeFunctions, cfg: ControllerConfig, fz: FuzzyConfig, period: float
) -> ca.Function:
    return follower_step_function(funcs, period, cfg, fz)


def _args(f: ca.Function, leader: np.ndarray, follower: np.ndarray, r: float, size: int) -> list:
    """The generated function's arguments from the C's arrays (by input name)."""
    slots = {
        "q_i": leader[0:3],
        "dq_i": leader[3:6],
        "q_j": leader[size : size + 3],
        "dq_j": leader[size + 3 : size + 6],
        "q_k": follower[0:3],
        "dq_k": follower[3:6],
        "r": np.array([r]),
    }
    return [slots[f.name_in(i)] for i in range(f.n_in())]


def scheme_reference_step(
    leader: np.ndarray,
    follower: np.ndarray,
    desired: np.ndarray,
    theta: np.ndarray,
    defaults: ControllerDefaults,
    fns: ControllerModel,
    leader_input: np.ndarray | None = None,
) -> StepResult:
    """``fsmc_step`` of an l-l or first-order model in Python (double): ``leader`` holds
    the reference robots' states one after the other, ``leader_input`` their inputs (zeros
    when not given). The first check that fails gives its code and leaves ``theta``."""
    sch = scheme_of(fns.relative_state)
    size = sch.state_size
    leader = np.asarray(leader, dtype=float).ravel()
    follower = np.asarray(follower, dtype=float).ravel()
    desired = np.asarray(desired, dtype=float).ravel()
    n_in = 2 * sch.n_refs
    ui = np.zeros(n_in) if leader_input is None else np.asarray(leader_input, float).ravel()
    if leader.shape != (sch.n_refs * size,) or follower.shape != (size,) or ui.shape != (n_in,):
        raise ValueError(f"leader needs {sch.n_refs * size} entries, follower {size}")
    theta = np.asarray(theta, dtype=float)
    r = defaults.radius
    cfg = defaults.controller
    fails: dict[str, bool] = {}
    rel: list[float] = []
    out: dict[str, np.ndarray] = {}

    def failed(name: str) -> bool:
        nonlocal rel
        if name == "inputs":
            return not all(np.all(np.isfinite(a)) for a in (leader, follower, ui))
        if name == "desired":
            need = desired[: 2 if sch.ll else 1]
            return not (np.all(np.isfinite(desired)) and np.all(need > r))
        if name == "l":
            res = fns.relative_state(*_args(fns.relative_state, leader, follower, r, size))
            rel = [float(v) for v in res[: 4 if sch.order == 2 else 2]]
            return not math.isfinite(rel[0])
        if name == "too_close":
            return rel[0] <= r or (sch.ll and rel[1] <= r)
        if name == "rates":
            return not all(math.isfinite(v) for v in rel[1:])
        if name == "g_inv":
            g = np.array(fns.G_inv(*_args(fns.G_inv, leader, follower, r, size)), dtype=float)
            det = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]  # the C's order (column-major)
            if not (np.all(np.isfinite(g)) and math.isfinite(det) and det != 0.0):
                return True
            return sch.ll and not (abs(det) * (r * SIN_GAMMA_MIN) <= 1.0)
        if not out:
            funcs = fns.scheme_functions or load_model(fns.model).functions
            f = _step(funcs, cfg, defaults.fuzzy, defaults.period)
            refs = leader.reshape(sch.n_refs, size).T
            res = f(refs[0:3], refs[3:6] if size == 6 else np.zeros((3, sch.n_refs)),
                    follower[0:3], follower[3:6] if size == 6 else np.zeros(3), desired,
                    theta, r, ui.reshape(sch.n_refs, 2).T)  # fmt: skip
            out.update(u=res[0].full().ravel(), s=res[1].full().ravel())
            out.update(d_hat=res[2].full().ravel(), theta=res[3].full())
        if name == "basis":
            return not np.all(np.isfinite(out["d_hat"]))
        if name == "u":
            return not np.all(np.isfinite(out["u"]))
        inc = np.abs(defaults.period * (out["s"] / np.asarray(cfg.gamma)))
        return not np.all(np.max(np.abs(theta), axis=0) + inc <= sys.float_info.max / 2)

    with np.errstate(all="ignore"):
        for check in STEP_CHECKS:
            if check.c_only or (check.adaptive and not cfg.compensated):
                continue
            fails[check.name] = failed(check.name)
            if fails[check.name]:
                return StepResult(CODE[check.code].value, None, None, None, theta)
    if not out:
        failed("u")
    return StepResult(0, out["u"], out["s"], out["d_hat"], out["theta"])

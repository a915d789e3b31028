"""The closed loop of :func:`runtime.sim.simulate.simulate`, one controller period at a time.

A second, independent implementation of the same simulated team, used as the
baseline of ``tests/benchmarks/bench_runtime.py`` and as the oracle of
``tests/runtime/test_simulation.py``. It shares with the runtime only

- the generated functions (``relative_state``, ``G_inv``, ``uncertainty_d``,
  ``robot_dynamics``), called one leader-follower pair or one robot at a time
  with NumPy arguments;
- the scenario data (``Scenario.draw_delta()`` for eq. 30, ``Scenario.disturbances()``
  for eq. 31).

The controller (eq. 13, 16, 19-21, batched over the followers, as NumPy naturally
is), the leader's tracker and reference unicycle, ``pi(t)`` of eq. 31 and the RK4 of
eq. 3 are the oracles beside this module (:mod:`tests.oracles.controller`,
:mod:`tests.oracles.leader`, :mod:`tests.oracles.plant`). Nothing of
``runtime/team/layout.py``, ``runtime/team/plant.py``,
``runtime/control/sliding_mode.py``'s step, the
leader's CasADi law or ``runtime/sim/simulate.py`` is used: the loop over periods, the
zero-order hold, the log and the stop rules are written here again. Per period ``n``
(``t = n T``), like ``runtime.team.layout``:

1. leader input from its tracker at the reference pose of ``t``;
2. per follower ``k`` of leader ``i``: ``x, dx`` and ``G^{-1}`` (generated), then
   ``u_k``, ``s``, ``d_hat``, ``Theta_{n+1}`` for all followers at once;
3. the true ``d`` of eq. (8) per follower (generated ``uncertainty_d``) for the log;
4. RK4 of every robot's eq. (3), ``T / dt`` steps of ``dt``, inputs held; the
   reference unicycle by one RK4 step of ``T``.

The log (a :class:`runtime.team.log.SimulationLog`, the container only) holds the
values at the start of each period. A period whose logged values are not all
finite ends the run before that row; a follower with ``l <= r`` ends it after that
row (as in the runtime).

``calls`` chooses how the generated functions are called: ``"plain"`` is the
ordinary ``f.call([...])`` a user writes (about 80 us per call on this
machine, most of it argument conversion), ``"buffer"`` CasADi's zero-copy
``Function.buffer()`` (well under 1 us per call): the fastest a Python loop
can call them, to show what a per-period loop costs when the calls are free.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from runtime.model.functions import ModelFunctions, load_model_functions
from runtime.scenario.spec import Scenario
from runtime.team.log import SimulationLog
from tests.oracles.controller import controller_step
from tests.oracles.leader import leader_control, reference_state, reference_step
from tests.oracles.plant import external_disturbance, team_rk4

CALLS = ("plain", "buffer")


class _Generated:
    """A generated function called with NumPy vectors; returns NumPy arrays (copies)."""

    def __init__(self, fn: ca.Function, calls: str) -> None:
        if calls not in CALLS:
            raise ValueError(f"calls must be one of {CALLS}, got {calls!r}")
        self.fn = fn
        self.calls = calls
        self.shapes = [fn.size_out(j) for j in range(fn.n_out())]
        if calls == "buffer":
            for j in range(fn.n_out()):
                if not fn.sparsity_out(j).is_dense():
                    raise ValueError(f"{fn.name()}: output {j} is sparse")
            self.buf, self.eval = fn.buffer()
            self.res = [np.zeros(s[0] * s[1]) for s in self.shapes]
            for j, a in enumerate(self.res):
                self.buf.set_res(j, memoryview(a))

    def __call__(self, *args: object) -> list[np.ndarray]:
        if self.calls == "plain":
            return [np.array(o) for o in self.fn.call(list(args))]
        keep = [np.ascontiguousarray(a, dtype=float).reshape(-1) for a in args]
        for j, a in enumerate(keep):
            self.buf.set_arg(j, memoryview(a))
        self.eval()
        # CasADi writes column-major
        return [a.reshape(s[1], s[0]).T.copy() for a, s in zip(self.res, self.shapes, strict=True)]


@dataclass
class NumpyRun:
    """The same fields as :class:`runtime.sim.simulate.Run` that the tests compare."""

    log: SimulationLog
    stop: tuple[str, float, int | None] | None  # (kind "close"/"nonfinite", time, follower id)
    seconds: float
    delta: np.ndarray


def simulate_numpy(
    scenario: Scenario,
    variant: str,
    funcs: ModelFunctions | None = None,
    *,
    calls: str = "plain",
) -> NumpyRun:
    """Run ``scenario`` under ``variant`` period by period (module docstring)."""
    funcs = funcs or load_model_functions(scenario.model)
    cfg = scenario.controller.with_variant(variant)
    rel = _Generated(funcs.relative_state, calls)
    ginv = _Generated(funcs.G_inv, calls)
    d_fn = _Generated(funcs.uncertainty_d, calls)
    dyn = _Generated(funcs.robot_dynamics, calls)

    N, F = len(scenario.robot_ids), len(scenario.followers)
    M = scenario.fuzzy.n_rules
    lidx = [int(j) for j in scenario.leader_indices()]
    T, dt, sub = scenario.controller_period, scenario.dt, scenario.controller_every
    n_periods = max(int(round(scenario.duration / T)), 1)
    r = np.array([scenario.radius])
    delta = scenario.draw_delta()
    specs = scenario.disturbances()
    x_d = scenario.desired()
    reference, lcfg = scenario.leader.reference, scenario.leader_controller

    # robots at rest at their poses, Theta = 0 (eq. 13), reference at the leader's pose
    X = np.hstack([scenario.initial_poses(), np.zeros((N, 3))])  # (N, 6), one row per robot
    ref_pose = np.array(scenario.leader.pose, dtype=float)
    Theta = np.zeros((F, M, 2))

    log = {
        "q": np.empty((n_periods, N, 3)), "dq": np.empty((n_periods, N, 3)),
        "l": np.empty((n_periods, F)), "psi": np.empty((n_periods, F)),
        "s": np.empty((n_periods, F, 2)), "u": np.empty((n_periods, F, 2)),
        "d": np.empty((n_periods, F, 2)), "d_hat": np.empty((n_periods, F, 2)),
        "theta_norm": np.empty((n_periods, F, 2)), "u_leader": np.empty((n_periods, 2)),
    }  # fmt: skip
    x, dx = np.empty((F, 2)), np.empty((F, 2))
    G_inv, d, d_0 = np.empty((F, 2, 2)), np.empty((F, 2)), np.zeros((F, 2))
    # every robot's input applied in the previous period (zero before the first): what
    # the ideal link carries to each follower as its leader's input u_i
    U_prev = np.zeros((N, 2))
    z2, z3 = np.zeros(2), np.zeros(3)
    stop = None
    done = 0
    start = time.perf_counter()
    for n in range(n_periods):
        t = n * T
        q, dq = X[:, :3], X[:, 3:]
        u_lead = leader_control(t, q[0], dq[0], reference_state(t, ref_pose, reference), lcfg)
        for f in range(F):
            i, k = lidx[f], f + 1
            args = (q[i], dq[i], q[k], dq[k], r)
            l_, psi_, dl_, dpsi_, _ = rel(*args)
            x[f] = (l_.item(), psi_.item())
            dx[f] = (dl_.item(), dpsi_.item())
            G_inv[f] = ginv(*args)[0]
            if cfg.feedforward:  # d_0 = L u_i + F: eq. (8) at Delta = 0, pi = 0
                d_0[f] = d_fn(*args[:4], U_prev[i], z2, z2, z2, z3, z3, r)[0].ravel()
        out = controller_step(x, dx, x_d, G_inv, Theta, T, cfg, scenario.fuzzy, d_0)
        U = np.vstack([u_lead, out.u])  # (N, 2)
        pi_t = external_disturbance(t, specs)
        for f in range(F):
            i, k = lidx[f], f + 1
            d[f] = d_fn(q[i], dq[i], q[k], dq[k], U[i], U[k], delta[i], delta[k],
                        pi_t[i], pi_t[k], r)[0].ravel()  # fmt: skip
        row = {"q": q, "dq": dq, "l": x[:, 0], "psi": x[:, 1], "s": out.s, "u": out.u,
               "d": d, "d_hat": out.d_hat, "u_leader": u_lead,
               "theta_norm": np.linalg.norm(out.Theta_next, axis=-2)}  # fmt: skip
        close = x[:, 0] <= scenario.radius  # the controller refuses l <= r: not logged
        if close.any():
            stop = ("close", t, scenario.followers[int(np.argmax(close))].id)
            break
        if not all(np.all(np.isfinite(v)) for v in row.values()):
            stop = ("nonfinite", t, None)
            break
        for key, v in row.items():
            log[key][n] = v
        done = n + 1
        X = team_rk4(dyn, X, U, delta, specs, t, dt, sub)
        U_prev = U
        ref_pose = reference_step(ref_pose, t, T, reference)
        Theta = out.Theta_next
    seconds = time.perf_counter() - start
    out_log = SimulationLog(
        **{key: v[:done].copy() for key, v in log.items()},
        t=np.arange(done) * T,
        robot_ids=np.array(scenario.robot_ids),
        follower_ids=np.array(scenario.follower_ids),
        leader_index=np.array(lidx),
        desired=x_d,
        controller=variant,
        scenario=scenario.name,
        radius=scenario.radius,
        delta=delta,
    )
    return NumpyRun(out_log, stop, seconds, delta)


def max_difference(
    a: SimulationLog, b: SimulationLog, keys: tuple[str, ...] | None = None
) -> dict[str, float]:
    """Per log field, ``max |a - b| / (1 + max |b|)`` (a relative-absolute mix, see tests)."""
    keys = keys or ("q", "dq", "l", "psi", "s", "u", "d", "d_hat", "u_leader")
    out = {}
    for key in keys:
        x, y = getattr(a, key), getattr(b, key)
        if x.shape != y.shape:
            out[key] = math.inf
            continue
        out[key] = float(np.max(np.abs(x - y)) / (1.0 + np.max(np.abs(y)))) if y.size else 0.0
    return out


__all__ = ["CALLS", "NumpyRun", "max_difference", "simulate_numpy"]

"""The log channels a run's step computes in CasADi's VM, and how the others are had.

Every run logs every channel of :data:`runtime.team.log.LOG_NAMES`. The Python backend's step
(:meth:`runtime.sim.plan.RunPlan.step`) computes only :func:`vm_channels` of them; the
chunk adds ``theta_norm``, and NumPy derives the others from what they compute, exactly
(the same IEEE operations in the same order, so the log holds the bits the full step
gives):

- ``theta_norm`` (``||Theta_q||`` of eq. 13 after the update of eq. 21): by the chunk, from
  each period's ``Theta_{n+1}`` as it passes to the next period
  (:func:`runtime.team.layout.chunk_function` with ``norms``: the vector sums of
  :func:`runtime.team.layout.theta_norms`, in the order of
  :func:`runtime.team.layout.theta_norm_function`), after the step's channels in ``L``;
- ``d`` (the true uncertainty of eq. 8, for the log only): from the logged states and the
  inputs at the plant, by the team plant's own operations (:class:`TrueD`), in one mapped
  call per chunk;
- with ideal ``[sensing]`` and ``[communication]`` (what a controller sees is the true
  state): ``l_seen, psi_seen`` are ``l, psi``, ``x_seen`` the followers' rows of ``X``,
  ``leader_seen`` the leader's state and the input it applied the period before;
- with no ``[actuators]`` limit: ``u_plant`` is ``[u_leader, u]`` through the plant's
  bounds ``fmin(fmax(u, -inf), inf)`` (a NaN becomes ``-inf``, as in the plant), and
  ``at_limit`` is 0.
"""

from __future__ import annotations

from typing import Any, cast

import casadi as ca
import numpy as np

from runtime.team.layout import TeamLayout
from runtime.team.log import LOG_NAMES, row_counts

#: What the controllers saw: equal to the true values when the views cannot differ.
SEEN = ("l_seen", "psi_seen", "x_seen", "leader_seen")
#: The inputs at the plant and the limit flags: derived when no limit is set.
AT_PLANT = ("u_plant", "at_limit")


def vm_channels(layout: TeamLayout, limited: bool) -> tuple[str, ...]:
    """The log channels the VM computes for a team of ``layout`` (``limited``: some robot
    has a finite input bound), in the order of :data:`runtime.team.log.LOG_NAMES`."""
    derived = {"theta_norm", "d"}  # the chunk's, and NumPy's
    if not layout.views_differ:
        derived.update(SEEN)
    if not limited:
        derived.update(AT_PLANT)
    return tuple(n for n in LOG_NAMES if n not in derived)


def split_rows(
    L: np.ndarray, layout: TeamLayout, channels: tuple[str, ...]
) -> dict[str, np.ndarray]:
    """The rows of a chunk's ``L`` by channel (views into ``L``): the step's ``channels``,
    then ``theta_norm`` (``2F`` rows, :func:`runtime.team.layout.chunk_function` with
    ``norms``)."""
    counts = row_counts(layout.n_robots, layout.n_followers)
    rows, i = {}, 0
    for n in (*channels, "theta_norm"):
        rows[n] = L[i : i + counts[n]]
        i += counts[n]
    return rows


class TrueD:
    """The log's ``d`` (eq. 8) of the periods of a chunk, from their logged states and inputs:
    :func:`runtime.team.step.true_d_function` mapped over the periods (the very operations of the
    team plant's ``d``), for a run with the robots' parameters ``P`` and radius ``r``;
    evaluated through CasADi's buffers on arrays kept per chunk length."""

    def __init__(self, fn: ca.Function, P: np.ndarray, r: float, T: float) -> None:
        self.fn, self.P, self.r, self.T = fn, np.asarray(P, dtype=float), float(r), T
        self._maps: dict[int, tuple] = {}

    def _map(self, K: int) -> tuple:
        if K not in self._maps:
            fn = self.fn.map(K)
            N = self.P.shape[1]
            t, X, U = np.zeros(K), np.zeros((6, N * K), order="F"), np.zeros((2, N * K), order="F")
            P, r = np.asfortranarray(np.tile(self.P, (1, K))), np.full(K, self.r)
            d = np.zeros((fn.size1_out(0), K), order="F")
            buffer, trigger = fn.buffer()
            mem = cast(Any, buffer)  # the stubs know only the C++ overload with a size
            for i, arr in enumerate((t, X, U, P, r)):
                mem.set_arg(i, memoryview(cast(Any, arr.reshape(-1, order="F"))))
            mem.set_res(0, memoryview(cast(Any, d.reshape(-1, order="F"))))
            # the buffer holds raw pointers: every array stays referenced here
            self._maps[K] = (buffer, trigger.func, trigger.args, t, X, U, d, P, r)
        return self._maps[K]

    def __call__(self, rows: dict[str, np.ndarray], first: int) -> np.ndarray:
        """``d`` (2F x K) of periods ``first .. first + K - 1``."""
        K = rows["X_log"].shape[1]
        _, evaluate, args, t, X, U, d, _, _ = self._map(K)
        t[:] = (first + np.arange(K, dtype=float)) * self.T  # (n0 + k) T, as the chunk has it
        X.reshape(-1, order="F")[:] = rows["X_log"].reshape(-1, order="F")
        U.reshape(-1, order="F")[:] = rows["u_plant"].reshape(-1, order="F")
        evaluate(*args)  # casadi's _function_buffer_eval
        return d.copy()


def complete_rows(
    rows: dict[str, np.ndarray],
    layout: TeamLayout,
    u_prev: np.ndarray,
    true_d: TrueD,
    first: int,
) -> dict[str, np.ndarray]:
    """Every channel of :data:`runtime.team.log.LOG_NAMES`, in its order: ``rows`` (what the VM
    computed for the ``K`` periods from ``first`` on) and the derived ones (module
    docstring). ``u_prev`` (``2 x N``) the inputs the plant applied in the period before the
    first of these."""
    N, F = layout.n_robots, layout.n_followers
    K = rows["l"].shape[1]
    out = dict(rows)
    if "u_plant" not in rows:
        u_cmd = np.vstack([rows["u_leader"], rows["u"]])  # vec of [u_leader, u_f] per period
        out["u_plant"] = np.fmin(np.fmax(u_cmd, -np.inf), np.inf)
        out["at_limit"] = np.zeros((N, K))
    if "d" not in rows:
        out["d"] = true_d(out, first)
    if "l_seen" not in rows:
        X = rows["X_log"]
        out["l_seen"], out["psi_seen"] = rows["l"], rows["psi"]
        out["x_seen"] = X[6:]
        applied = np.hstack([np.asarray(u_prev, dtype=float).reshape(-1, 1, order="F"),
                             out["u_plant"][:, : K - 1]])  # fmt: skip
        seen = np.empty((8 * F, K))
        for f, j in enumerate(layout.leader_index):
            seen[8 * f : 8 * f + 6] = X[6 * j : 6 * j + 6]
            seen[8 * f + 6 : 8 * f + 8] = applied[2 * j : 2 * j + 2]
        out["leader_seen"] = seen
    return {n: out[n] for n in LOG_NAMES}


__all__ = [
    "AT_PLANT",
    "SEEN",
    "TrueD",
    "complete_rows",
    "split_rows",
    "vm_channels",
]

"""NumPy oracle of the plant: eq. (3) by hand and RK4 with the inputs held.

``robot_rhs`` is eq. (3) of one robot written out, ``ddq = [-ydot thetadot, xdot
thetadot, 0] + B (I + Delta) u + pi`` with ``B = [[cos theta, 0], [sin theta, 0],
[0, 1]]``; :func:`team_rk4` integrates a whole team with any per-robot dynamics
(the generated ``robot_dynamics`` in :mod:`tests.oracles.loop`);
:func:`external_disturbance` is ``pi_n(t)`` of eq. (31) and :func:`delta_matrix`
``Delta_n`` of eq. (3) as NumPy arrays (the product builds both in CasADi,
:func:`runtime.team.plant.disturbance_mx`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from runtime.scenario.disturbances import ExternalDisturbance


def external_disturbance(t: float, specs: Sequence[ExternalDisturbance]) -> np.ndarray:
    """``pi_n(t) = amplitude_n sin(omega_n t + phase_n)`` (eq. 31) of every robot, ``(N, 3)``."""
    amp = np.array([s.amplitude for s in specs], dtype=float).reshape(len(specs), 3)
    omega = np.array([s.omega for s in specs], dtype=float)
    phase = np.array([s.phase for s in specs], dtype=float)
    return np.sin(omega * float(t) + phase)[:, None] * amp


def delta_matrix(eps: np.ndarray) -> np.ndarray:
    """``Delta = diag(eps, eps')`` (eq. 3): ``(2,) -> (2, 2)`` or ``(N, 2) -> (N, 2, 2)``."""
    eps = np.asarray(eps, dtype=float)
    out = np.zeros((*eps.shape[:-1], 2, 2))
    out[..., 0, 0] = eps[..., 0]
    out[..., 1, 1] = eps[..., 1]
    return out


def robot_rhs(
    state: np.ndarray,
    u: Sequence[float],
    delta: Sequence[float] = (0.0, 0.0),
    pi: Sequence[float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """``d/dt [x, y, theta, xdot, ydot, thetadot]`` of eq. (3), ``Delta`` (eq. 30), ``pi``."""
    x, y, th, xd, yd, thd = state
    a = (1.0 + delta[0]) * u[0]
    b = (1.0 + delta[1]) * u[1]
    return np.array(
        [xd, yd, thd, -yd * thd + math.cos(th) * a + pi[0], xd * thd + math.sin(th) * a + pi[1],
         b + pi[2]]
    )  # fmt: skip


def rk4(rhs: Callable[[np.ndarray], np.ndarray], state: np.ndarray, dt: float) -> np.ndarray:
    """One RK4 step of ``d state / dt = rhs(state)`` (time-invariant over the step)."""
    k1 = rhs(state)
    k2 = rhs(state + 0.5 * dt * k1)
    k3 = rhs(state + 0.5 * dt * k2)
    k4 = rhs(state + dt * k3)
    return state + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def team_rk4(
    dynamics: Callable[..., tuple[np.ndarray, np.ndarray]],
    X: np.ndarray,
    U: np.ndarray,
    delta: np.ndarray,
    specs: tuple,
    t: float,
    dt: float,
    substeps: int,
) -> np.ndarray:
    """``substeps`` RK4 steps of eq. (3) for every robot (rows of ``X``), inputs held.

    ``dynamics(q, dq, u, Delta, pi) -> (qdot, ddq)`` per robot; ``pi(tau)`` of eq. (31)
    from ``specs`` at every RK4 stage time.
    """

    def rhs(state: np.ndarray, tau: float) -> np.ndarray:
        pi_t = external_disturbance(tau, specs)
        out = np.empty_like(state)
        for n in range(state.shape[0]):
            qdot, ddq = dynamics(state[n, :3], state[n, 3:], U[n], delta[n], pi_t[n])
            out[n, :3], out[n, 3:] = np.ravel(qdot), np.ravel(ddq)
        return out

    for j in range(substeps):
        tj = t + j * dt
        k1 = rhs(X, tj)
        k2 = rhs(X + 0.5 * dt * k1, tj + 0.5 * dt)
        k3 = rhs(X + 0.5 * dt * k2, tj + 0.5 * dt)
        k4 = rhs(X + dt * k3, tj + dt)
        X = X + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return X

"""The multi-robot plant: every robot follows eq. (3), integrated with RK4.

Each robot ``n`` has its own parameter variation ``Delta_n`` (eq. 30, constant
over a run) and disturbance ``pi_n(t)`` (eq. 31); the inputs are held constant
over a controller period (zero-order hold) while the plant takes ``substeps``
RK4 steps of ``dt``. The dynamics are the generated ``robot_dynamics``.

Glossary: ``X`` the team state, a ``6 x N`` matrix whose column ``n`` is
``[x, y, theta, xdot, ydot, thetadot]`` of robot ``n``; ``U`` the ``2 x N`` inputs.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca


def disturbance_mx(t: ca.MX, amp: ca.MX, omega: ca.MX, phase: ca.MX) -> ca.MX:
    """``pi_n(t)`` of eq. (31) for every robot, ``3 x N``: ``amp[:, n] sin(omega_n t +
    phase_n)`` from the run-time ``amp`` (3 x N), ``omega`` and ``phase`` (1 x N)."""
    wave = ca.sin(omega * t + phase)  # 1 x N
    return amp * ca.repmat(wave, 3, 1)


def rk4(f: Callable[[ca.SX, ca.SX], ca.SX], x: ca.SX, t: ca.SX, dt: float, substeps: int) -> ca.SX:
    """``substeps`` classical RK4 steps of ``dt`` of ``dx/dtau = f(x, tau)`` from ``x`` at
    ``t``, unrolled (the plant of eq. 3 and of eq. 1 integrate with it)."""
    for j in range(substeps):
        tj = t + j * dt
        k1 = f(x, tj)
        k2 = f(x + 0.5 * dt * k1, tj + 0.5 * dt)
        k3 = f(x + 0.5 * dt * k2, tj + 0.5 * dt)
        k4 = f(x + dt * k3, tj + dt)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def robot_rk4_function(robot_dynamics: ca.Function, dt: float, substeps: int) -> ca.Function:
    """One robot over a controller period, as straight-line SX:
    ``robot_rk4(t, x[6], u[2], Delta[2], amp[3], omega, phase) -> x_next``,
    ``substeps`` RK4 steps of ``dt`` of eq. (3) with ``pi(tau) = amp sin(omega tau + phase)``
    (eq. 31) and ``u`` held."""
    t, x0, u = ca.SX.sym("t"), ca.SX.sym("x", 6), ca.SX.sym("u", 2)
    delta, amp = ca.SX.sym("Delta", 2), ca.SX.sym("amp", 3)
    omega, phase = ca.SX.sym("omega"), ca.SX.sym("phase")

    def f(x: ca.SX, tau: ca.SX) -> ca.SX:
        pi = amp * ca.sin(omega * tau + phase)
        qdot, ddq = robot_dynamics(x[0:3], x[3:6], u, delta, pi)
        return ca.vertcat(qdot, ddq)

    x = rk4(f, x0, t, dt, substeps)
    return ca.Function(
        "robot_rk4",
        [t, x0, u, delta, amp, omega, phase],
        [x],
        ["t", "x", "u", "Delta", "amp", "omega", "phase"],
        ["x_next"],
        {"cse": True},
    )


def team_rk4_function(robot_dynamics: ca.Function, n: int, dt: float, substeps: int) -> ca.Function:
    """``(t, X[6 x N], U[2 x N], Delta[2 x N], amp[3 x N], omega[1 x N], phase[1 x N]) ->
    X_next``: :func:`robot_rk4_function` mapped over the team (the C of a large team stays
    a loop); the uncertainties are run-time inputs, one column per robot (``t`` shared)."""
    return robot_rk4_function(robot_dynamics, dt, substeps).map(n)

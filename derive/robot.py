"""The single-robot model of eq. (1)-(3), symbolically.

Glossary (per robot n): ``q = [x, y, theta]`` the pose (eq. 1's tau_n),
``dq`` its rates, ``u = [alpha, beta]`` the inputs (order 2: accelerations,
eq. 3; order 1: ``[v, w]``, eq. 1), ``Delta = diag(eps, eps')`` the parameter
variation, ``pi = [pi_x, pi_y, pi_theta]`` the mixed model uncertainty and
disturbance, ``c`` the lateral damping and ``v_perp = -xdot sin(theta) + ydot
cos(theta)`` the velocity across the wheels.

Model-file options beyond the paper: ``[robot] lateral_damping = c`` adds the
viscous acceleration ``-c v_perp [-sin(theta), cos(theta), 0]`` to eq. (3) (a known
drift: it enters F of eq. 7); ``disturbance = "matched"`` keeps only the parts of
``pi`` that act where the inputs act, ``B(theta) [pi_x cos(theta) + pi_y sin(theta),
pi_theta]`` (no disturbance across the wheels).

Eq. (3) as printed multiplies ``Delta_n u_n`` by a matrix with four rows
(``[cos, 0; sin, 0; sin, 0; 0, 1]``), which cannot be added to 3-vectors; the
input matrix that eq. (1) implies, ``B(theta) = [cos, 0; sin, 0; 0, 1]``, is
used for both channels (see :data:`TRANSCRIPTION_FINDINGS` in ``paper.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.model_file import ModelSpec


@dataclass(frozen=True)
class Robot:
    """Symbols and dynamics of one robot ``n`` (eq. 1-3)."""

    label: str
    q: sp.Matrix  # [x, y, theta]
    dq: sp.Matrix  # [xdot, ydot, thetadot]
    u: sp.Matrix  # [alpha, beta] (order 2) or [v, w] (order 1)
    Delta: sp.Matrix  # [eps, eps'] (the diagonal of Delta_n), zeros when not modelled
    pi: sp.Matrix  # the disturbance as it enters eq. (3); zeros when not modelled
    delta_symbols: tuple[sp.Symbol, ...]  # the declared Delta symbols (always present)
    pi_symbols: tuple[sp.Symbol, ...]  # the declared pi symbols (always present)
    lateral_damping: sp.Expr = sp.S.Zero  # c [1/s] of the viscous force across the wheels

    @property
    def theta(self) -> sp.Symbol:
        return self.q[2]

    def B(self) -> sp.Matrix:
        """The input matrix of eq. (1), also the control channel of eq. (3)."""
        th = self.theta
        return sp.Matrix([[sp.cos(th), 0], [sp.sin(th), 0], [0, 1]])

    def lateral_velocity(self) -> sp.Expr:
        """``v_perp = -xdot sin(theta) + ydot cos(theta)``: zero under constraint (2)."""
        th = self.theta
        return -self.dq[0] * sp.sin(th) + self.dq[1] * sp.cos(th)

    def drift(self) -> sp.Matrix:
        """The velocity-product term of eq. (3), ``[-ydot*thetadot, xdot*thetadot, 0]``,
        plus the lateral damping ``-c v_perp [-sin(theta), cos(theta), 0]`` when modelled."""
        out = sp.Matrix([-self.dq[1] * self.dq[2], self.dq[0] * self.dq[2], 0])
        if self.lateral_damping != 0:
            th = self.theta
            across = sp.Matrix([-sp.sin(th), sp.cos(th), 0])
            out += -self.lateral_damping * self.lateral_velocity() * across
        return out

    def effective_input(self) -> sp.Matrix:
        """``(I_2 + Delta_n) u_n``: the input as the plant receives it (eq. 3, 7)."""
        return sp.Matrix([(1 + self.Delta[j]) * self.u[j] for j in range(2)])

    def highest_derivative(self, order: int) -> sp.Matrix:
        """Order 2: ``ddq`` of eq. (3). Order 1: ``dq`` of eq. (1) with the same uncertainty."""
        forced = self.B() * self.effective_input() + self.pi
        if order == 2:
            return self.drift() + forced
        return forced


def make_robot(label: str, spec: ModelSpec) -> Robot:
    """The symbols of robot ``label`` under the model's assumptions."""
    x, y, th = sp.symbols(f"x_{label} y_{label} theta_{label}", real=True)
    dx, dy, dth = sp.symbols(f"dx_{label} dy_{label} dtheta_{label}", real=True)
    if spec.order == 2:
        u = sp.symbols(f"alpha_{label} beta_{label}", real=True)
    else:
        u = sp.symbols(f"v_{label} w_{label}", real=True)
    eps = sp.symbols(f"epsilon_{label} epsilonp_{label}", real=True)
    pis = sp.symbols(f"pi_{label}x pi_{label}y pi_{label}theta", real=True)
    Delta = sp.Matrix(eps) if spec.parameter_variation else sp.zeros(2, 1)
    if spec.disturbance == "additive":
        pi = sp.Matrix(pis)
    elif spec.disturbance == "matched":
        along = pis[0] * sp.cos(th) + pis[1] * sp.sin(th)
        pi = sp.Matrix([sp.cos(th) * along, sp.sin(th) * along, pis[2]])
    else:
        pi = sp.zeros(3, 1)
    return Robot(
        label=label,
        q=sp.Matrix([x, y, th]),
        dq=sp.Matrix([dx, dy, dth]),
        u=sp.Matrix(u),
        Delta=Delta,
        pi=pi,
        delta_symbols=tuple(eps),
        pi_symbols=tuple(pis),
        lateral_damping=sp.nsimplify(spec.lateral_damping, rational=True),
    )


def robot_radius() -> sp.Symbol:
    """The robots' radius ``r`` (all robots identical, §2.1)."""
    return sp.Symbol("r", positive=True)


def castor_offset(spec: ModelSpec, r: sp.Symbol) -> sp.Expr:
    """Distance from the centre to the measured point: ``r`` (eq. 4) or the file's number."""
    if spec.castor_offset is None:
        return r
    return sp.nsimplify(spec.castor_offset, rational=True)

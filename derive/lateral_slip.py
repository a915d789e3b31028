"""The lateral slip of eq. (3): what drives the velocity across the wheels.

Glossary: ``v_perp = -xdot sin(theta) + ydot cos(theta)`` is a robot's velocity
across its wheels (zero under the nonholonomic constraint, eq. 2);
``pi_perp = pi_y cos(theta) - pi_x sin(theta)`` is the part of the disturbance
``pi`` of eq. (3) across the wheels.

For the order-2 model, differentiating ``v_perp`` along eq. (3) gives the identity

    d/dt v_perp = pi_perp

The inputs ``u = [alpha, beta]`` and the parameter variation ``Delta`` cancel
(they act along the heading and on the rotation, through ``B(theta)``), and no
``v_perp`` term remains: the lateral velocity is neither controllable nor damped.
Under an additive ``pi`` it is the integral of ``pi_perp``, so a disturbance whose
component across the wheels has a non-zero mean along the motion (the sinusoids of
eq. 31 beating against the heading's rotation) makes the robots slide sideways
without bound.
For the order-1 model (eq. 1 with ``pi``) ``v_perp = pi_perp`` itself: a bounded
slip. Without ``pi``, or with a matched ``pi`` (``disturbance = "matched"``), the
constraint (2) is preserved: ``v_perp`` stays zero. A lateral damping ``c``
(``[robot] lateral_damping``) adds ``-c v_perp``: a first-order lag, bounded by
``max|pi_perp| / c``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.model_file import ModelSpec
from derive.robot import make_robot


@dataclass(frozen=True)
class LateralSlip:
    """The derived lateral-slip identity of one model."""

    order: int
    quantity: str  # "d/dt v_perp" (order 2) or "v_perp" (order 1)
    expression: sp.Expr  # what that quantity equals, over theta and pi
    depends_on_input: bool  # u or Delta appears: the slip is controllable
    damped: bool  # a v_perp term appears (order 2): the slip decays by itself
    driven: bool  # pi appears: the disturbance drives the slip
    disturbance: str  # the model file's uncertainty.disturbance
    damping: float  # the model file's robot.lateral_damping c [1/s]

    @property
    def finding(self) -> str:
        """One sentence on the consequence, for the check and the report."""
        if self.order == 1:
            if self.driven:
                return (
                    "v_perp = pi_y cos(theta) - pi_x sin(theta): the lateral slip is the "
                    "disturbance across the wheels itself (bounded by |pi|), no input reaches it"
                )
            return "v_perp = 0: the nonholonomic constraint (2) holds"
        if not self.driven:
            why = (
                "pi is matched (it acts only where the inputs act)"
                if (self.disturbance == "matched")
                else "without pi"
            )
            return (
                f"d/dt v_perp = {'-c v_perp' if self.damped else '0'}: {why}, the constraint "
                "(2) is preserved (v_perp stays zero from rest)"
            )
        if self.damped:
            return (
                f"d/dt v_perp = -{self.damping:g} v_perp + pi_y cos(theta) - pi_x sin(theta): "
                f"the lateral damping makes the slip a first-order lag (time constant "
                f"{1.0 / self.damping:.3g} s), bounded by max|pi_perp| / c = "
                f"{1.0 / self.damping:.3g} max|pi_perp|; no input reaches it"
            )
        return (
            "d/dt v_perp = pi_y cos(theta) - pi_x sin(theta): no input reaches the lateral "
            "velocity and nothing damps it, so the additive pi of eq. (31) drives a pure "
            "integrator, v_perp(t) = v_perp(0) + integral of pi_perp, which drifts without "
            "bound wherever pi_perp has a non-zero mean along the motion"
        )

    def to_json(self) -> dict:
        return {
            "quantity": self.quantity,
            "equals": str(self.expression),
            "controllable": self.depends_on_input,
            "damped": self.damped,
            "driven_by_pi": self.driven,
            "finding": self.finding,
        }


def lateral_slip(spec: ModelSpec) -> LateralSlip:
    """Derive ``d/dt v_perp`` (order 2, eq. 3) or ``v_perp`` (order 1, eq. 1) for ``spec``."""
    robot = make_robot("k", spec)
    th = robot.theta
    dx, dy, _ = robot.dq
    v_perp = robot.lateral_velocity()
    highest = robot.highest_derivative(spec.order)
    if spec.order == 2:
        rates = {dx: highest[0], dy: highest[1]}
        expr = sum(sp.diff(v_perp, s) * rates.get(s, 0) for s in (dx, dy))
        expr += sp.diff(v_perp, th) * robot.dq[2]
        quantity = "d/dt v_perp"
    else:
        expr = -highest[0] * sp.sin(th) + highest[1] * sp.cos(th)
        quantity = "v_perp"
    expr = sp.simplify(sp.expand(sp.expand_trig(expr)))
    inputs = set(robot.u) | set(robot.delta_symbols)
    free = expr.free_symbols
    damped = spec.order == 2 and bool(free & {dx, dy})
    return LateralSlip(
        order=spec.order,
        quantity=quantity,
        expression=expr,
        depends_on_input=bool(free & inputs),
        damped=damped,
        driven=bool(free & set(robot.pi_symbols)),
        disturbance=spec.disturbance,
        damping=spec.lateral_damping,
    )


__all__ = ["LateralSlip", "lateral_slip"]

"""The options of the MuJoCo plant (``[plant.mujoco]`` of a scenario), each with its
physical meaning and default.

A scenario chooses its plant with ``plant = "model"`` (eq. 3 integrated by RK4, the
default) or ``plant = "mujoco"``; the options need the table form::

    [plant]
    use = "mujoco"            # "model" | "mujoco"
    [plant.mujoco]
    mass = 0.5                # ...

Every option is a number in SI units unless said otherwise (:data:`OPTION_DOCS`); the
nominal ``mass`` and ``inertia`` are the paper's ``m_n``, ``J_n`` (§2): the controller's
``u = [alpha, beta]`` becomes ``F = m alpha``, ``sigma = J beta`` with them, and the
bodies' true values are ``m / (1 + eps)`` and ``J / (1 + eps')`` with the run's Delta
(eq. 30), so that ``F / m_true = (1 + eps) alpha`` as in eq. (3). This module reads and
checks them; it does not need MuJoCo (:mod:`runtime.sim.plants.mujoco` does).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass

from runtime.base.config import Table

#: The plants a scenario may name.
PLANTS = ("model", "mujoco")
#: MuJoCo's integrators (``<option integrator>``).
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: The command that installs the MuJoCo plant's one dependency (its pin is pyproject.toml's).
INSTALL = "pip install mujoco==4.2.0"

#: option -> (unit, physical meaning); the order of ``docs/physics.md``'s table.
OPTION_DOCS: dict[str, tuple[str, str]] = {
    "mass": ("kg", "nominal mass m of a robot (wheels included): F = m alpha"),
    "inertia": (
        "kg m^2",
        "nominal moment of inertia J about the vertical axis: sigma = J beta; "
        "default m r^2 / 2 (a uniform disc of the robot's radius)",
    ),
    "wheel_radius": ("m", "radius of the two driven wheels"),
    "track_width": ("m", "distance between the two wheels' contact points; default 1.6 r"),
    "wheel_mass": ("kg", "mass of one wheel (a part of m); its spin inertia is m_w rho^2 / 2"),
    "armature": (
        "kg m^2",
        "the motor's rotor inertia reflected to the wheel (gear ratio squared times the "
        "rotor's): MuJoCo's joint armature; it filters the torque's chattering",
    ),
    "wheel_friction": ("-", "sliding friction coefficient between a wheel and the floor"),
    "castor_friction": ("-", "sliding friction coefficient of the castors (0: frictionless)"),
    "torque_limit": ("N m", "largest torque a wheel's motor gives (the motor's saturation)"),
    "motor": ("true/false", "the DC-motor model below between the torque asked and given"),
    "torque_constant": ("N m / A", "DC motor: torque per ampere, k_t (at the wheel)"),
    "resistance": ("ohm", "DC motor: armature resistance R"),
    "back_emf": ("V s / rad", "DC motor: back-EMF constant k_e (at the wheel)"),
    "voltage_limit": ("V", "DC motor: largest voltage the driver applies"),
    "timestep": ("s", "MuJoCo's physics step; default controller_period / substeps"),
    "substeps": ("-", "physics steps per controller period (the inputs are held over them)"),
    "integrator": (
        '"Euler" | "RK4" | "implicit" | "implicitfast"',
        "MuJoCo's integrator (Euler: semi-implicit, MuJoCo's default)",
    ),
    "contact_time": (
        "s",
        "time constant of the contacts' soft constraint (MuJoCo's solref, critically "
        "damped): smaller is stiffer; at least two physics steps",
    ),
    "noslip_iterations": ("-", "MuJoCo's no-slip solver iterations (0: off; soft friction)"),
    "disturbance": (
        '"model" | "none"',
        "model: the scenario's pi of eq. (31) as a force m_true [pi_x, pi_y] and a torque "
        "J_true pi_theta at each chassis' centre of mass; none: no external force",
    ),
    "stop_on_contact": (
        "true/false",
        "a contact between two robots' bodies stops the run (false: they push each other)",
    ),
    "max_slip": (
        "-",
        "a wheel whose slip ratio |rho omega - v| / max(|rho omega|, |v|, slip_speed) "
        "stays above this for slip_time stops the run (0 rolling, 1 spinning in place "
        "or sliding locked, 2 turning against its motion)",
    ),
    "slip_time": ("s", "how long a wheel may slip beyond max_slip before the run stops"),
    "slip_speed": ("m/s", "the speed below which the slip ratio is taken relative to it"),
    "max_tilt": ("rad", "a chassis tilted further than this from upright has tipped over"),
}


@dataclass(frozen=True)
class MujocoOptions:
    """The checked ``[plant.mujoco]`` options (:data:`OPTION_DOCS`); ``inertia``,
    ``track_width`` and ``timestep`` of ``None`` take their defaults from the scenario
    (:meth:`resolved`)."""

    mass: float = 0.5
    inertia: float | None = None
    wheel_radius: float = 0.02
    track_width: float | None = None
    wheel_mass: float = 0.01
    armature: float = 1e-5
    wheel_friction: float = 1.0
    castor_friction: float = 0.0
    torque_limit: float = 0.04
    motor: bool = False
    torque_constant: float = 0.02
    resistance: float = 2.0
    back_emf: float = 0.02
    voltage_limit: float = 6.0
    timestep: float | None = None
    substeps: int = 1
    contact_time: float = 0.02
    noslip_iterations: int = 0
    integrator: str = "Euler"
    disturbance: str = "model"
    stop_on_contact: bool = True
    max_slip: float = 0.5
    slip_time: float = 0.5
    slip_speed: float = 0.05
    max_tilt: float = math.radians(30.0)

    def resolved(self, radius: float, controller_period: float) -> MujocoOptions:
        """The options with every default filled in for a robot of ``radius`` run every
        ``controller_period``."""
        return MujocoOptions(
            **(
                asdict(self)
                | {
                    "inertia": self.inertia if self.inertia is not None else
                    0.5 * self.mass * radius**2,
                    "track_width": self.track_width if self.track_width is not None else
                    1.6 * radius,
                    "timestep": controller_period / self.substeps,
                }
            )
        )  # fmt: skip

    def to_json(self) -> dict:
        return asdict(self)


_NUMBERS = (
    "mass", "inertia", "wheel_radius", "track_width", "wheel_mass", "torque_limit",
    "torque_constant", "resistance", "back_emf", "voltage_limit", "slip_speed", "slip_time",
    "contact_time",
)  # fmt: skip


def parse_mujoco_options(
    data: Mapping, source: str, radius: float, controller_period: float
) -> MujocoOptions:
    """``[plant.mujoco]`` of a scenario checked into :class:`MujocoOptions` (defaults
    resolved); every problem names the file and the dotted key."""
    t = Table(data, source, "plant.mujoco", allowed=tuple(OPTION_DOCS))
    base = MujocoOptions()
    values: dict = {}
    for key in _NUMBERS:
        if key in t:
            values[key] = t.number(key, above=0.0)
    for key in ("wheel_friction", "castor_friction", "armature"):
        if key in t:
            values[key] = t.number(key, at_least=0.0)
    if "max_slip" in t:
        values["max_slip"] = t.number("max_slip", above=0.0)
    if "max_tilt" in t:
        values["max_tilt"] = t.number("max_tilt", above=0.0, at_most=math.pi / 2)
    for key in ("motor", "stop_on_contact"):
        if key in t:
            values[key] = t.boolean(key)
    if "substeps" in t:
        values["substeps"] = t.integer("substeps", minimum=1)
    if "noslip_iterations" in t:
        values["noslip_iterations"] = t.integer("noslip_iterations", minimum=0)
    if "integrator" in t:
        values["integrator"] = t.choice("integrator", INTEGRATORS)
    if "disturbance" in t:
        values["disturbance"] = t.choice("disturbance", ("model", "none"))
    if "timestep" in t:
        step = t.number("timestep", above=0.0)
        ratio = controller_period / step
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-6 * ratio:
            raise t.error(
                "timestep",
                f"must divide controller_period = {controller_period!r} a whole number of "
                f"times, got {step!r}",
            )
        if "substeps" in values and values["substeps"] != n:
            raise t.error("substeps", f"is {values['substeps']}, timestep gives {n}")
        values["substeps"] = n
    opts = MujocoOptions(**(asdict(base) | values)).resolved(radius, controller_period)
    assert opts.track_width is not None and opts.timestep is not None
    if opts.contact_time < 2.0 * opts.timestep:
        raise t.error(
            "contact_time",
            f"{opts.contact_time!r} s is less than two physics steps of {opts.timestep!r} s "
            "(MuJoCo's contacts go unstable): raise it or the substeps",
        )
    if opts.track_width > 2.0 * radius + 2.0 * opts.wheel_radius:
        raise t.error("track_width", f"{opts.track_width!r} m is wider than the robot")
    if 2.0 * opts.wheel_mass >= opts.mass:
        raise t.error("wheel_mass", f"two wheels of {opts.wheel_mass!r} kg outweigh mass")
    return opts


def parse_plant(top: Table, radius: float, controller_period: float) -> tuple[str, tuple]:
    """The scenario's ``plant`` key: ``(name, options)``, ``options`` the checked
    ``[plant.mujoco]`` as sorted ``(key, value)`` pairs (a scenario is hashable data)."""
    if "plant" not in top:
        return "model", ()
    raw = top.raw("plant")
    if isinstance(raw, str):
        return top.choice("plant", PLANTS), ()
    t = top.table("plant", allowed=("use", "mujoco"))
    name = t.choice("use", PLANTS, "mujoco" if "mujoco" in t else "model")
    if "mujoco" not in t:
        return name, ()
    raw_opts = t.table("mujoco", allowed=tuple(OPTION_DOCS)).data
    parse_mujoco_options(raw_opts, top.source, radius, controller_period)
    return name, tuple(sorted(raw_opts.items()))

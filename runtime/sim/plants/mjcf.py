"""The team's MJCF: every robot of a scenario as a MuJoCo body, generated.

A robot (§2, Fig. 1) is a free chassis with two driven wheels on one axle and two
castors:

- the chassis: a cylinder of the scenario's ``radius`` r, its centre of mass at the
  midpoint of the wheels' axle (the point ``(x, y)`` of eq. 1 and 3), with the true mass
  ``m / (1 + eps) - 2 m_w`` and the true inertia ``J / (1 + eps') - 2 (m_w (b/2)^2 +
  I_w,z)`` about the vertical (Delta of eq. 30 against the nominal ``m``, ``J`` of
  ``[plant.mujoco]``), so that the robot as a whole has ``m / (1 + eps)`` and
  ``J / (1 + eps')``;
- two wheels of radius rho, ``b / 2`` either side of the centre (``b`` the track width),
  each on a hinge along the body's y axis driven by a torque motor (``ctrlrange`` the
  torque limit); a wheel is a sphere of radius rho (one contact point, the rolling
  contact of a thin wheel) with the inertia of a disc of mass ``m_w``;
- two castor spheres, one ahead at the model's castor offset ``d`` (``r`` for the paper)
  and one behind, with the ``castor_friction`` (frictionless by default); the site
  ``robot<id>_measured`` is the measured point, ``d`` ahead of the centre (eq. 4).

Wheels and castors touch the floor only, the chassis cylinders each other only: two
robots collide when their round bodies (§2: "round with 2r diameter") meet. The floor is
frictionless itself (MuJoCo takes the larger coefficient of two geoms in
contact), so each contact has the wheel's or the castor's coefficient. Robots are named
by their paper number: ``robot<id>``, ``robot<id>_left`` (the wheel at ``+b/2``),
``robot<id>_right``, motors ``robot<id>_left_motor``, ``robot<id>_right_motor``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from runtime.fsmc.model import load_controller_model
from runtime.scenario.plant_options import MujocoOptions, parse_mujoco_options
from runtime.scenario.spec import Scenario

#: Half height of the chassis cylinder [m].
CHASSIS_HALF_HEIGHT = 0.012
#: MuJoCo's frictional-to-normal impedance ratio (elliptic cones): friction this much
#: stiffer than the normal contact, so that a rolling wheel creeps little.
IMPRATIO = 10.0
#: Collision bits of the parts that roll on the floor (wheels, castors): they touch the
#: floor only; the chassis (bits 2/2) touch each other only, the robots' round footprint.
ROLLING = 'contype="0" conaffinity="1"'
#: Height of the chassis' centre of mass above the floor, as a fraction of the wheel
#: radius (batteries low in the chassis): directly below the axle's midpoint, so the
#: planar dynamics are eq. (3)'s; low, so that the torques of the paper's transients do
#: not tip the robot over.
COM_HEIGHT = 0.4
#: The castors' gap above the floor [m]: the wheels carry the robot's weight (its
#: traction), the castors catch it when it pitches by more than about a degree.
CASTOR_CLEARANCE = 1e-3
#: Radius of a castor sphere as a fraction of the wheel radius.
CASTOR_FRACTION = 0.25


@dataclass(frozen=True)
class RobotBody:
    """One robot's true mass properties and geometry (module docstring)."""

    mass: float  # the whole robot's true mass, m / (1 + eps)
    inertia: float  # the whole robot's true inertia about the vertical, J / (1 + eps')
    chassis_mass: float
    chassis_inertia: tuple[float, float, float]
    wheel_inertia: tuple[float, float, float]  # about the body's x, y (the axle), z


def mujoco_options(scenario: Scenario) -> MujocoOptions:
    """The scenario's ``[plant.mujoco]`` options, defaults resolved."""
    return parse_mujoco_options(
        dict(scenario.plant_options),
        scenario.source or scenario.name,
        scenario.radius,
        scenario.controller_period,
    )


def castor_offset(scenario: Scenario) -> float:
    """The measured point's distance ahead of a robot's centre: the model's castor offset
    (eq. 4), the radius for the paper's model."""
    offset = load_controller_model(scenario.model, any_scheme=True).castor_offset(scenario.radius)
    return scenario.radius if offset is None else offset


def robot_body(opts: MujocoOptions, eps: float, eps_prime: float) -> RobotBody:
    """The true mass properties of a robot with parameter variations ``eps, eps'`` (eq. 30):
    the whole robot has ``m / (1 + eps)`` and ``J / (1 + eps')``, so that eq. (3)'s
    ``(1 + eps) alpha`` is ``F / m_true`` for ``F = m alpha``."""
    assert opts.inertia is not None and opts.track_width is not None
    mass = opts.mass / (1.0 + eps)
    inertia = opts.inertia / (1.0 + eps_prime)
    mw, rho = opts.wheel_mass, opts.wheel_radius
    wheel = (mw * rho**2 / 4.0, mw * rho**2 / 2.0, mw * rho**2 / 4.0)
    chassis_mass = mass - 2.0 * mw
    chassis_z = inertia - 2.0 * (mw * (opts.track_width / 2.0) ** 2 + wheel[2])
    if chassis_mass <= 0.0 or chassis_z <= 0.0:
        raise ValueError(
            f"the wheels ({mw} kg each) leave no mass or inertia to the chassis "
            f"(m = {mass:.4g} kg, J = {inertia:.4g} kg m^2)"
        )
    tilt = 0.5 * chassis_z  # a disc's inertia about a horizontal axis is half its axial one
    return RobotBody(mass, inertia, chassis_mass, (tilt, tilt, chassis_z), wheel)


def _num(x: float) -> str:
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def team_mjcf(scenario: Scenario, delta: np.ndarray, opts: MujocoOptions | None = None) -> str:
    """The MJCF (text) of the scenario's team at its initial poses with the drawn Delta
    (``(N, 2)``, eq. 30), leader first."""
    opts = opts or mujoco_options(scenario)
    assert opts.track_width is not None and opts.timestep is not None
    r, rho, b = scenario.radius, opts.wheel_radius, opts.track_width
    d = castor_offset(scenario)
    rc = CASTOR_FRACTION * rho
    hc = min(CHASSIS_HALF_HEIGHT, 0.8 * rho)
    castor_condim = 3 if opts.castor_friction > 0.0 else 1
    com_z = (COM_HEIGHT - 1.0) * rho  # the chassis' centre of mass, from the axle
    lines = [
        f"<mujoco model={quoteattr('formation ' + scenario.name)}>",
        "  <!-- generated by formation-smc from a scenario; docs/physics.md describes it -->",
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{_num(opts.timestep)}" noslip_iterations='
        f'"{opts.noslip_iterations}" cone="elliptic" impratio="{_num(IMPRATIO)}" '
        f'integrator="{opts.integrator}"/>',
        '  <visual><global offwidth="1280" offheight="720"/></visual>',
        f'  <default><geom solref="{_num(opts.contact_time)} 1"/></default>',
        "  <worldbody>",
        '    <light pos="0 0 5" dir="0 0 -1"/>',
        '    <geom name="floor" type="plane" size="0 0 0.05" condim="1" friction="0 0 0" '
        'contype="1" conaffinity="0" rgba="0.85 0.85 0.85 1"/>',
    ]
    poses = scenario.initial_poses()
    for j, rid in enumerate(scenario.robot_ids):
        body = robot_body(opts, float(delta[j, 0]), float(delta[j, 1]))
        x, y, th = (float(v) for v in poses[j])
        name = f"robot{rid}"
        colour = "0.8 0.2 0.2 1" if j == 0 else "0.2 0.4 0.8 1"
        quat = _vec(math.cos(th / 2), 0.0, 0.0, math.sin(th / 2))
        lines += [
            f'    <body name="{name}" pos="{_vec(x, y, rho)}" quat="{quat}">',
            f'      <freejoint name="{name}_free"/>',
            f'      <inertial pos="{_vec(0.0, 0.0, com_z)}" mass="{_num(body.chassis_mass)}" '
            f'diaginertia="{_vec(*body.chassis_inertia)}"/>',
            f'      <geom name="{name}_chassis" type="cylinder" size="{_vec(r, hc)}" '
            f'contype="2" conaffinity="2" rgba="{colour}"/>',
        ]
        for side, xc in (("front", d), ("rear", -d)):
            lines.append(
                f'      <geom name="{name}_castor_{side}" type="sphere" size="{_num(rc)}" '
                f'pos="{_vec(xc, 0.0, rc + CASTOR_CLEARANCE - rho)}" condim="{castor_condim}" '
                f'friction="{_num(opts.castor_friction)} 0 0" {ROLLING} rgba="0.3 0.3 0.3 1"/>'
            )
        lines.append(
            f'      <site name="{name}_measured" pos="{_vec(d, 0.0, hc)}" size="0.006" '
            'rgba="1 0.8 0 1"/>'
        )
        for side, yw in (("left", b / 2), ("right", -b / 2)):
            lines += [
                f'      <body name="{name}_{side}" pos="{_vec(0.0, yw, 0.0)}">',
                f'        <joint name="{name}_{side}_hinge" type="hinge" axis="0 1 0" '
                f'armature="{_num(opts.armature)}"/>',
                f'        <inertial pos="0 0 0" mass="{_num(opts.wheel_mass)}" '
                f'diaginertia="{_vec(*body.wheel_inertia)}"/>',
                f'        <geom name="{name}_{side}_wheel" type="sphere" size="{_num(rho)}" '
                f'condim="3" friction="{_num(opts.wheel_friction)} 0 0" {ROLLING} '
                'rgba="0.1 0.1 0.1 1"/>',
                "      </body>",
            ]
        lines.append("    </body>")
    lines += ["  </worldbody>", "  <actuator>"]
    limit = _num(opts.torque_limit)
    for rid in scenario.robot_ids:
        for side in ("left", "right"):
            lines.append(
                f'    <motor name="robot{rid}_{side}_motor" joint="robot{rid}_{side}_hinge" '
                f'gear="1" ctrlrange="-{limit} {limit}"/>'
            )
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)

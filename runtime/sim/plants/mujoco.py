"""The team on MuJoCo: torque-driven robots with wheels, castors and contacts.

The controller's ``u = [alpha, beta]`` (§2: ``alpha = F / m``, ``beta = sigma / J`` with
the nominal ``m``, ``J``) becomes the two wheel torques through the nominal mass,
inertia, wheel radius rho and track width b. A wheel of torque ``tau`` pushes the robot
with ``tau / rho`` at its contact, so ``F = (tau_R + tau_L) / rho`` and ``sigma =
(tau_R - tau_L) b / (2 rho)``; inverted (:func:`wheel_torques`)::

    tau_R = rho / 2 (m alpha + 2 J beta / b),   tau_L = rho / 2 (m alpha - 2 J beta / b)

then each torque is saturated at the motor's ``torque_limit``; with ``motor = true`` a DC
motor stands between (:func:`motor_torques`): the driver applies the voltage that would
give the torque asked, ``V = R tau / k_t + k_e omega``, clipped to the voltage limit,
and the motor gives ``k_t (V - k_e omega) / R``.

Measurement (what a real robot's sensors give): the pose of the measured point (the site
``robot<id>_measured``, the castor offset ahead of the centre) and the chassis heading,
and their velocities, from MuJoCo's state; the centre's state ``[x, y, theta, xdot,
ydot, thetadot]`` the controller works with follows from them (``theta`` continued
across ``+-pi``).

The paper's pi (eq. 31) is an external force ``m_true [pi_x, pi_y]`` and torque
``J_true pi_theta`` at each chassis' centre of mass (``disturbance = "model"``), updated
every physics step. The stops physics adds (:meth:`MujocoPlant.stop_reason`): a contact
between two robots, a chassis tilted beyond ``max_tilt``, a wheel's slip ratio beyond
``max_slip`` for longer than ``slip_time``, a non-finite MuJoCo state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.scenario.disturbances import ExternalDisturbance
from runtime.scenario.plant_options import INSTALL, MujocoOptions
from runtime.scenario.spec import Scenario
from runtime.sim.plants.mjcf import castor_offset, mujoco_options, robot_body, team_mjcf

#: How long the team settles on the floor before t = 0 [s] (:meth:`MujocoPlant.reset`).
SETTLE = 0.05
#: Controller periods between the physics' stop checks (contacts, tilt, slip, finite).
CHECK_EVERY = 10
#: Reason prefixes of the stops this plant adds (``Stop.reason`` starts with one).
CONTACT, TIPPED, SLIP, NONFINITE_PHYSICS = "contact", "tipped", "slip", "nonfinite-physics"


def import_mujoco() -> Any:
    """The ``mujoco`` module, or a one-line refusal naming the install command."""
    try:
        import mujoco  # type: ignore[import-untyped]
    except ImportError:
        raise FormationError(f"plant 'mujoco' needs the MuJoCo Python package: {INSTALL}") from None
    return mujoco


def wheel_torques(U: np.ndarray, opts: MujocoOptions) -> np.ndarray:
    """``(2, N)`` torques ``[tau_L, tau_R]`` of inputs ``U = [alpha, beta]`` (2 x N) through
    the nominal ``F = m alpha``, ``sigma = J beta`` (module docstring), unsaturated."""
    assert opts.inertia is not None and opts.track_width is not None
    F = opts.mass * U[0]
    sigma = opts.inertia * U[1]
    turn = 2.0 * sigma / opts.track_width
    half = 0.5 * opts.wheel_radius
    return np.vstack([half * (F - turn), half * (F + turn)])


def motor_torques(asked: np.ndarray, omega: np.ndarray, opts: MujocoOptions) -> np.ndarray:
    """The torques the wheels get for the torques ``asked`` at wheel speeds ``omega``:
    the DC-motor model when ``opts.motor`` (module docstring), then the torque limit."""
    tau = asked
    if opts.motor:
        k_t, k_e, R = opts.torque_constant, opts.back_emf, opts.resistance
        V = np.clip(R * asked / k_t + k_e * omega, -opts.voltage_limit, opts.voltage_limit)
        tau = k_t * (V - k_e * omega) / R
    return np.clip(tau, -opts.torque_limit, opts.torque_limit)


class MujocoPlant:
    """A team on MuJoCo (module docstring); the ``Plant`` of :mod:`runtime.sim.plants`.

    ``xml`` is the team's MJCF (:func:`runtime.sim.plants.mjcf.team_mjcf`), ``robot_ids``
    its robots in team order, ``mass``, ``inertia`` the true ones per robot (for pi),
    ``disturbances`` each robot's pi (eq. 31), ``period`` the controller period."""

    #: The plant's name in a run's results (``Run.plant``, ``metrics.json``).
    name = "mujoco"

    def __init__(
        self,
        xml: str,
        robot_ids: Sequence[int],
        opts: MujocoOptions,
        offset: float,
        period: float,
        mass: np.ndarray,
        inertia: np.ndarray,
        disturbances: Sequence[ExternalDisturbance],
    ) -> None:
        mj = import_mujoco()
        self.mj = mj
        self.model = mj.MjModel.from_xml_string(xml)
        self.data = mj.MjData(self.model)
        self.opts, self.offset, self.period = opts, float(offset), float(period)
        self.n = len(robot_ids)
        self.ids = [int(i) for i in robot_ids]
        name = mj.mj_name2id
        obj = mj.mjtObj
        self.bodies = np.array([name(self.model, obj.mjOBJ_BODY, f"robot{i}") for i in robot_ids])
        self.sites = [name(self.model, obj.mjOBJ_SITE, f"robot{i}_measured") for i in robot_ids]
        joints = [
            [name(self.model, obj.mjOBJ_JOINT, f"robot{i}_{s}_hinge") for s in ("left", "right")]
            for i in robot_ids
        ]
        self.wheel_dofs = np.array([[self.model.jnt_dofadr[j] for j in js] for js in joints]).T
        self.wheel_qpos = np.array([[self.model.jnt_qposadr[j] for j in js] for js in joints]).T
        free = [name(self.model, obj.mjOBJ_JOINT, f"robot{i}_free") for i in robot_ids]
        self.free_qpos = np.array([self.model.jnt_qposadr[j] for j in free])
        self.free_dof = np.array([self.model.jnt_dofadr[j] for j in free])
        #: robot of each geom (-1: the floor)
        root = self.model.body_rootid[self.model.geom_bodyid]
        robot_of_body = {int(b): k for k, b in enumerate(self.bodies)}
        self.geom_robot = np.array([robot_of_body.get(int(b), -1) for b in root])
        self.substeps = max(int(round(period / self.model.opt.timestep)), 1)
        self.mass, self.inertia = np.asarray(mass, float), np.asarray(inertia, float)
        self.amp = np.array([p.amplitude for p in disturbances], dtype=float).T  # 3 x N
        self.omega = np.array([p.omega for p in disturbances], dtype=float)
        self.phase = np.array([p.phase for p in disturbances], dtype=float)
        self.disturbed = opts.disturbance == "model" and bool(np.any(self.amp != 0.0))
        self._theta = np.zeros(self.n)
        self._slipping = np.zeros((2, self.n))  # how long each wheel has slipped [s]
        self._stop: str | None = None
        self._X = np.zeros((6, self.n))
        self._pose_idx = self.free_qpos[:, None] + np.arange(7)
        self._twist_idx = self.free_dof[:, None] + np.arange(6)
        self._periods = 0
        # eq. 31's pi of every robot as the entries of xfrc_applied it sets (module docstring)
        flat = self.data.xfrc_applied.reshape(-1)
        assert np.shares_memory(flat, self.data.xfrc_applied)
        self._push_flat = flat
        self._push_idx = (6 * self.bodies[None, :] + np.array([0, 1, 5])[:, None]).ravel()
        self._push_scale = (np.vstack([self.mass, self.mass, self.inertia]) * self.amp).ravel()
        self._push_omega = np.tile(self.omega, 3)
        self._push_phase = np.tile(self.phase, 3)
        self._push_terms = (
            self._push_scale.tolist(),
            self._push_omega.tolist(),
            self._push_phase.tolist(),
        )
        #: :func:`wheel_torques` as a matrix: ``[tau_L; tau_R] = A [alpha; beta]``
        self._torques = wheel_torques(np.eye(2), opts)
        self._measure = _MeasuredState(self.model, self.data, self.free_qpos, self.free_dof, offset)
        self._bad_qacc = int(mj.mjtWarning.mjWARN_BADQACC)
        self._bad_seen = 0
        self.xml = xml

    # ------------------------------------------------------------------ the Plant

    def reset(self, X0: np.ndarray) -> None:
        """Put every robot at its column of ``X0`` (6 x N): the centre at ``(x, y)``,
        heading ``theta``, moving with ``(xdot, ydot, thetadot)`` and its wheels rolling
        with it, resting on the floor: the team first settles for :data:`SETTLE` s with
        its motors off (the contacts take their static load), then the poses and
        velocities are set again and the clock starts at 0."""
        mj, m, dat = self.mj, self.model, self.data
        mj.mj_resetData(m, dat)
        self._place(X0)
        mj.mj_step(m, dat, max(int(round(SETTLE / m.opt.timestep)), 1))
        z = [float(dat.qpos[a + 2]) for a in self.free_qpos]
        dat.qvel[:] = 0.0
        dat.act[:] = 0.0
        dat.time = 0.0
        self._place(X0, z)
        dat.warning[self._bad_qacc].number = 0
        mj.mj_forward(m, dat)
        self._bad_seen = 0
        self._stop = None
        self._slipping[:] = 0.0
        self._periods = 0

    def _place(self, X0: np.ndarray, z: Sequence[float] | None = None) -> None:
        dat = self.data
        assert self.opts.track_width is not None
        rho, half_b = self.opts.wheel_radius, 0.5 * self.opts.track_width
        for k in range(self.n):
            x, y, th, xd, yd, thd = (float(v) for v in X0[:, k])
            a = self.free_qpos[k]
            h = rho if z is None else z[k]
            dat.qpos[a : a + 7] = [x, y, h, math.cos(th / 2), 0.0, 0.0, math.sin(th / 2)]
            v = self.free_dof[k]
            dat.qvel[v : v + 6] = [xd, yd, 0.0, 0.0, 0.0, thd]  # angular: the body's frame
            fwd = math.cos(th) * xd + math.sin(th) * yd
            dat.qvel[self.wheel_dofs[0, k]] = (fwd - thd * half_b) / rho
            dat.qvel[self.wheel_dofs[1, k]] = (fwd + thd * half_b) / rho
            self._theta[k] = th

    def step(self, U: np.ndarray) -> np.ndarray:
        """Hold ``U`` (2 x N, ``[alpha, beta]``) for one controller period and return the
        measured team state (6 x N); a stop (:meth:`stop_reason`) is noted on the way.
        Without the motor model the torques are the period's (one ``mj_step`` call for
        its substeps, or one per substep to update pi)."""
        mj, m, dat = self.mj, self.model, self.data
        A, U = self._torques, np.asarray(U, dtype=float)  # wheel_torques, entry by entry
        asked = np.vstack([A[0, 0] * U[0] + A[0, 1] * U[1], A[1, 0] * U[0] + A[1, 1] * U[1]])
        ctrl = dat.ctrl
        if not self.opts.motor:
            ctrl[:] = np.clip(asked, -self.opts.torque_limit, self.opts.torque_limit).ravel("F")
            if not self.disturbed:
                mj.mj_step(m, dat, self.substeps)
        if self.disturbed or self.opts.motor:
            for _ in range(self.substeps):
                if self.opts.motor:
                    ctrl[:] = motor_torques(asked, dat.qvel[self.wheel_dofs], self.opts).ravel("F")
                if self.disturbed:
                    self._push(dat.time)
                mj.mj_step(m, dat, 1)
        X = self.measure()
        self._periods += 1
        if self._stop is None and self._periods % CHECK_EVERY == 0:
            self._stop = self._check(X)
        return X

    def stop_reason(self) -> str | None:
        """Why the physics cannot go on (module docstring), or None."""
        return self._stop

    # ------------------------------------------------------------------ helpers

    def _push(self, t: float) -> None:
        """pi (eq. 31) at ``t`` as forces and torques on the chassis (``xfrc_applied``:
        ``m_true pi_x``, ``m_true pi_y``, ``J_true pi_theta``)."""
        # libm's sin entry by entry (as the C loop's), not NumPy's vectorised one
        sin = math.sin
        self._push_flat[self._push_idx] = [
            k * sin(w * t + p) for k, w, p in zip(*self._push_terms, strict=True)
        ]

    def measure(self) -> np.ndarray:
        """The team state (6 x N) from the measured points' poses and velocities
        (:class:`_MeasuredState`), ``theta`` continued across +-pi from the last one."""
        X = self._measure(self._theta)
        self._theta = X[2].copy()
        return X

    def reason(self, kind: str | None, a: int, b: int, value: float) -> str | None:
        """The words of a physics stop (``kind``: "state", "qacc", "contact", "tipped",
        "slip"; ``a``, ``b``: the robots' team indices, or a wheel's side and robot;
        ``value``: the time, the chassis axis' vertical component or the slip ratio)."""
        if kind == "state":
            return f"{NONFINITE_PHYSICS}: MuJoCo's state is not finite"
        if kind == "qacc":  # MuJoCo resets the state it cannot integrate
            return (
                f"{NONFINITE_PHYSICS}: MuJoCo's accelerations became non-finite or huge at "
                f"t = {value:.4g} s (unstable: a smaller timestep, heavier wheels or "
                "more armature)"
            )
        if kind == "contact":
            return f"{CONTACT}: robots {self.ids[a]} and {self.ids[b]} touch"
        if kind == "tipped":
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, value))))
            return f"{TIPPED}: robot {self.ids[a]} tilted {tilt:.1f} deg (max_tilt)"
        if kind == "slip":
            return (
                f"{SLIP}: robot {self.ids[b]}'s {('left', 'right')[a]} wheel slips, ratio "
                f"{value:.3g} > max_slip = {self.opts.max_slip:g} for more than "
                f"slip_time = {self.opts.slip_time:g} s"
            )
        return None

    def _check(self, X: np.ndarray) -> str | None:
        """The first physics stop of this period, or None."""
        dat = self.data
        if not (np.all(np.isfinite(dat.qpos)) and np.all(np.isfinite(dat.qvel))):
            return self.reason("state", 0, 0, 0.0)
        if dat.warning[self._bad_qacc].number > self._bad_seen:
            return self.reason("qacc", 0, 0, float(dat.time))
        ncon = dat.ncon
        if ncon and self.opts.stop_on_contact:
            g1, g2 = dat.contact.geom1[:ncon], dat.contact.geom2[:ncon]
            r1, r2 = self.geom_robot[g1], self.geom_robot[g2]
            hit = (r1 >= 0) & (r2 >= 0) & (r1 != r2)
            if hit.any():
                i = int(np.argmax(hit))
                return self.reason("contact", int(r1[i]), int(r2[i]), 0.0)
        up = dat.xmat[self.bodies, 8]  # the chassis z axis' vertical component
        tilted = up < math.cos(self.opts.max_tilt)
        if tilted.any():
            k = int(np.argmax(tilted))
            return self.reason("tipped", k, 0, float(up[k]))
        return self._slip(X)

    def _slip(self, X: np.ndarray) -> str | None:
        assert self.opts.track_width is not None
        rho, half_b = self.opts.wheel_radius, 0.5 * self.opts.track_width
        omega = self.data.qvel[self.wheel_dofs]  # 2 x N: left, right
        fwd = np.cos(X[2]) * X[3] + np.sin(X[2]) * X[4]
        v = np.vstack([fwd - half_b * X[5], fwd + half_b * X[5]])
        roll = rho * omega
        ratio = np.abs(roll - v) / np.maximum.reduce(
            [np.abs(roll), np.abs(v), np.full_like(v, self.opts.slip_speed)]
        )
        over = ratio > self.opts.max_slip
        self._slipping = np.where(over, self._slipping + CHECK_EVERY * self.period, 0.0)
        bad = self._slipping > self.opts.slip_time
        if not bad.any():
            return None
        side, k = np.unravel_index(int(np.argmax(bad)), bad.shape)
        return self.reason("slip", int(side), int(k), float(ratio[side, k]))


class _MeasuredState:
    """The team state (6 x N) read from MuJoCo's ``qpos``, ``qvel`` by one call of a CasADi
    SX Function on MuJoCo's own arrays (CasADi's buffer interface: no copies, one call
    whatever the team's size).

    Each chassis' pose and twist are the state after the step (the derived ``xpos``,
    ``site_xpos`` are a step behind): the measured point ``p_bar = p + R [d, 0, 0]`` and
    its velocity ``v + omega x R [d, 0, 0]`` (``omega = R b``, ``b`` the body-frame angular
    velocity, ``R`` the quaternion's rotation), the heading ``atan2(R_10, R_00)`` continued
    from the previous one (``theta_prev + atan2(sin, cos)`` of the change), and the
    centre's state from them."""

    def __init__(
        self, model: Any, data: Any, free_qpos: np.ndarray, free_dof: np.ndarray, d: float
    ) -> None:
        n = len(free_qpos)
        key = (
            int(model.nq),
            int(model.nv),
            tuple(map(int, free_qpos)),
            tuple(map(int, free_dof)),
            float(d),
        )
        fn = _MEASURES.get(key)
        if fn is None:
            if len(_MEASURES) >= 16:
                _MEASURES.pop(next(iter(_MEASURES)))
            fn = _MEASURES[key] = _measure_function(*key)
        #: the measurement as a CasADi Function (the C loop's, runtime/sim/plants/mujoco_c.py)
        self.function = fn
        self._prev = np.zeros(n)
        self._out = np.zeros((6, n), order="F")
        self._buffer, self._evaluate = fn.buffer()
        mem = cast(Any, self._buffer)  # the stubs know only the C++ overload with a size
        for i, arr in enumerate((data.qpos, data.qvel, self._prev)):
            assert arr.flags.c_contiguous and arr.dtype == np.float64
            mem.set_arg(i, memoryview(cast(Any, arr)))
        mem.set_res(0, memoryview(cast(Any, self._out.reshape(-1, order="F"))))
        self._data = data  # MuJoCo's arrays, read in place by every call

    def __call__(self, theta_prev: np.ndarray) -> np.ndarray:
        """The team state (a new array) after the last step, headings continued from
        ``theta_prev``."""
        self._prev[:] = theta_prev
        self._evaluate()
        return self._out.copy()


#: :func:`_measure_function` of each team layout built in this process.
_MEASURES: dict[tuple, ca.Function] = {}


def _measure_function(
    nq: int, nv: int, free_qpos: tuple[int, ...], free_dof: tuple[int, ...], d: float
) -> ca.Function:
    """The SX Function ``(qpos, qvel, theta_prev) -> X`` of :class:`_MeasuredState`."""
    n = len(free_qpos)
    qpos, qvel = ca.SX.sym("qpos", nq), ca.SX.sym("qvel", nv)
    prev = ca.SX.sym("theta_prev", n)
    cols = []
    for k in range(n):
        a, v0 = int(free_qpos[k]), int(free_dof[k])
        w0, w1, w2, w3 = (qpos[a + i] for i in range(3, 7))
        b0, b1, b2 = (qvel[v0 + i] for i in range(3, 6))
        r00 = 1 - 2 * (w2 * w2 + w3 * w3)
        r10 = 2 * (w1 * w2 + w0 * w3)
        r20 = 2 * (w1 * w3 - w0 * w2)
        wx = r00 * b0 + 2 * (w1 * w2 - w0 * w3) * b1 + 2 * (w1 * w3 + w0 * w2) * b2
        wy = r10 * b0 + (1 - 2 * (w1 * w1 + w3 * w3)) * b1 + 2 * (w2 * w3 - w0 * w1) * b2
        wz = r20 * b0 + 2 * (w2 * w3 + w0 * w1) * b1 + (1 - 2 * (w1 * w1 + w2 * w2)) * b2
        change = ca.atan2(r10, r00) - prev[k]
        th = prev[k] + ca.atan2(ca.sin(change), ca.cos(change))
        ox, oy, oz = d * r00, d * r10, d * r20  # R [d, 0, 0]
        vx = qvel[v0] + wy * oz - wz * oy
        vy = qvel[v0 + 1] + wz * ox - wx * oz
        c, s = ca.cos(th), ca.sin(th)
        cols.append(
            ca.vertcat(
                qpos[a] + ox - d * c,
                qpos[a + 1] + oy - d * s,
                th,
                vx + d * s * wz,
                vy - d * c * wz,
                wz,
            )
        )
    return ca.Function("measured_state", [qpos, qvel, prev], [ca.vertcat(*cols)])


def mujoco_team(scenario: Scenario, delta: np.ndarray) -> MujocoPlant:
    """The scenario's team on MuJoCo with the drawn Delta (``(N, 2)``, eq. 30): its MJCF
    (:func:`runtime.sim.plants.mjcf.team_mjcf`, kept as ``plant.xml``) compiled."""
    import_mujoco()
    opts = mujoco_options(scenario)
    xml = team_mjcf(scenario, delta, opts)
    bodies = [robot_body(opts, float(e), float(ep)) for e, ep in delta]
    plant = MujocoPlant(
        xml,
        scenario.robot_ids,
        opts,
        castor_offset(scenario),
        scenario.controller_period,
        np.array([b.mass for b in bodies]),
        np.array([b.inertia for b in bodies]),
        scenario.disturbances(),
    )
    return plant

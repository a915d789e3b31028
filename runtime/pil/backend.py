"""``formation simulate --backend pil``: every follower's controller on the target.

Per controller period ``n`` (``t = n T``), as in the C backend's loop
(``templates/csim/driver.c.jinja``):

1. one ``S`` frame per follower (:mod:`runtime.pil.protocol`): the leader's and
   the follower's states, ``x^d`` and the leader's input of the previous period
   (``u_i``, the leader's message over an ideal link), rounded to float; the target runs
   ``fsmc_step`` (eq. 11-21) on that follower's ``fsmc_controller`` and answers
   ``u``, the return code, ``l, psi, s, d_hat`` and ``||Theta_q||``;
2. the plant on the host: the C backend's plant Function
   (:func:`runtime.team.step.team_plant_function`: the leader's tracker, the true d of
   eq. 8, RK4 of eq. 3), called through the narrow interface
   ``plant(t, X, ref, u_f, P, r) -> X_next, ref_next, u_leader, d, U, at_limit``
   (``U``: the inputs applied within the actuator limits).

The run stops like the other backends (``l <= r``, a refusal or a non-finite
value, a robot over the speed limit, Ctrl-C), keeping the log of the periods
before; a failure of the link (:class:`~runtime.pil.target.LinkError`: a lost,
garbled or refused frame, a hung or crashed target) ends it the same way, with
one line saying what.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from runtime.control.sliding_mode import VARIANTS, nominal_d_function
from runtime.fsmc.codes import CODE
from runtime.fsmc.defaults import controller_defaults
from runtime.fsmc.model import ControllerModel
from runtime.model.functions import ModelFunctions
from runtime.pil import protocol
from runtime.pil.firmware import Firmware, built_firmware
from runtime.pil.machines import DEFAULT, MACHINES
from runtime.pil.target import REPLY_TIMEOUT, LinkError, Target, qemu_command
from runtime.scenario.spec import Scenario
from runtime.sim.plan import RunPlan
from runtime.sim.recording import Ending, Recording
from runtime.team.stops import CLOSE, NONFINITE, SPEED, Problem, Stop

#: Targets of the PIL backend: an emulated board, or the host twin of the firmware.
TARGETS = (*MACHINES, "host")
TOO_CLOSE = CODE["FSMC_ERR_TOO_CLOSE"].value


@dataclass(frozen=True)
class Link:
    """How to start a target: the firmware and which of its builds."""

    firmware: Firmware
    target: str = ""  # "host" for the host twin, else the firmware's board
    icount: bool = False
    timeout: float = REPLY_TIMEOUT

    def start(self) -> Target:
        fmt = self.firmware.real_format
        if self.target == "host":
            return Target([str(self.firmware.host)], "the host twin", self.timeout, fmt)
        board = self.firmware.machine.name
        elf = self.firmware.elf_icount if self.icount else self.firmware.elf
        cmd = qemu_command(elf, icount=self.icount, machine=board)
        return Target(cmd, f"the PIL target (QEMU {board})", self.timeout, fmt)


def firmware_for(
    scenario: Scenario, funcs: ModelFunctions, target: str = DEFAULT, real: str = "float"
) -> Firmware:
    """The firmware with this scenario's controller defaults for board ``target`` in
    ``real`` (built or cached)."""
    return built_firmware(
        ControllerModel(
            funcs.name, funcs.relative_state, funcs.G_inv, nominal_d_function(funcs.uncertainty_d)
        ),
        controller_defaults(scenario),
        f"formation simulate {scenario.name} --backend pil --target {target} --real {real}",
        target,
        real,
    )


def run(
    plan: RunPlan,
    rec: Recording,
    *,
    link: Link | None = None,
    on_target: Callable[[Target], None] | None = None,
) -> Ending:
    """The plan's run with the controllers on the target; fills ``rec.store`` like the
    other backends and polls ``rec`` for Ctrl-C every period. A failed link ends the run
    with its stop. ``on_target`` is called with the target before it is closed (its
    statistics). The plan is one of an l-psi team of an order-2 model in ideal sensing
    and links (:func:`runtime.sim.plan.make_plan` refuses the others). Without ``link``,
    the firmware of the plan's board (``plan.target``, default :data:`DEFAULT`) in its
    real type (``plan.real``, default float)."""
    scenario, variant, funcs = plan.scenario, plan.variant, plan.paper
    assert funcs is not None  # make_plan refuses the other teams on pil
    lay = plan.layout
    plant = plan.team_plant()
    n_periods, P, store, every = plan.n_periods, plan.robot_parameters, rec.store, rec.every
    link = link or Link(firmware_for(scenario, funcs, plan.target or DEFAULT, plan.real or "float"))
    U_prev = np.zeros((2, lay.n_robots))
    F = lay.n_followers
    T = scenario.controller_period
    desired = np.asarray(scenario.desired(), dtype=float)
    limit = np.inf if scenario.speed_limit is None else float(scenario.speed_limit)
    X = np.array(plan.X0, dtype=float)
    ref = np.array(scenario.leader.pose, dtype=float)
    done = 0
    try:
        target = link.start()
    except LinkError as exc:
        return Ending(0, stop=Stop(str(exc), 0.0, None))
    try:
        _start(target, variant, F)
        while done < n_periods:
            problem = _period(
                target,
                scenario,
                funcs,
                plant,
                done,
                (X, ref, U_prev),
                P,
                store,
                every,
                lay.leader_index,
                desired,
                limit,
            )
            if problem is not None:
                return Ending(done, problem)
            done += 1
            if done % 64 == 0:
                rec.update(done)
            stopped = rec.interrupted(done)
            if stopped is not None:
                return stopped
        if on_target is not None:
            on_target(target)
        if not np.all(np.isfinite(X)):
            return Ending(done, Problem(done, NONFINITE, None))
    except LinkError as exc:
        return Ending(done, stop=Stop(str(exc), done * T, None))
    finally:
        target.close()
    return Ending(done)


def _start(target: Target, variant: str, n_followers: int) -> None:
    info = target.hello()
    size = 8 if target.real_format == "d" else 4
    if info["version"] != protocol.VERSION or info["sizeof_real"] != size:
        raise LinkError(f"{target.what} speaks another protocol: {info}")
    if n_followers > info["max_followers"]:
        raise LinkError(
            f"{target.what} holds {info['max_followers']} controllers, the team has "
            f"{n_followers} followers"
        )
    rc = target.init(VARIANTS.index(variant), n_followers)
    if rc != 0:
        raise LinkError(f"{target.what}: fsmc_init returned {rc}")


def _period(
    target: Target,
    scenario: Scenario,
    funcs: ModelFunctions,
    plant: ca.Function | Callable,
    n: int,
    state: tuple[np.ndarray, np.ndarray, np.ndarray],
    P: np.ndarray,
    store: dict[str, np.ndarray],
    every: int,
    leader_index: tuple[int, ...],
    desired: np.ndarray,
    limit: float,
) -> Problem | None:
    """Period ``n``: the controllers on the target, the plant here; ``state`` =
    ``(X, ref, U_prev)`` is advanced in place (``U_prev``: every robot's input applied
    in the previous period, each follower's ``u_i``). The problem that stops the run at
    ``n``, or None."""
    X, ref, U_prev = state
    F = len(leader_index)
    t = n * scenario.controller_period
    # the leader's message over an ideal link: its state and its previous input (u_i)
    frames = b"".join(
        protocol.step_request(
            f,
            [*X[:, leader_index[f]], *X[:, f + 1], *desired[f], *U_prev[:, leader_index[f]]],
            target.real_format,
        )
        for f in range(F)
    )
    target.send(frames)  # every follower's frame in flight, then the replies
    replies = [protocol.step_reply(target.receive(), target.real_format) for _ in range(F)]
    logged = n % every == 0
    col = n // every
    u_f = np.zeros((2, F))
    close_f, refused = -1, False
    for f, (rc, vals) in enumerate(replies):
        if rc == 0:
            u_f[:, f] = vals[0:2]
            if logged:
                store["l"][f, col] = vals[2]
                store["psi"][f, col] = vals[3]
                store["s"][2 * f : 2 * f + 2, col] = vals[4:6]
                store["d_hat"][2 * f : 2 * f + 2, col] = vals[6:8]
                store["u"][2 * f : 2 * f + 2, col] = vals[0:2]
                store["theta_norm"][2 * f : 2 * f + 2, col] = vals[8:10]
            if not np.all(np.isfinite(vals[8:10])):
                refused = True
        elif rc == TOO_CLOSE and close_f < 0:
            close_f = f
        elif rc != TOO_CLOSE:
            refused = True
    if close_f >= 0:
        lead, fol = X[:, leader_index[close_f]], X[:, close_f + 1]
        rel = funcs.relative_state(lead[:3], lead[3:], fol[:3], fol[3:], scenario.radius)
        return Problem(n, CLOSE, close_f, float(np.asarray(rel[0]).ravel()[0]))
    if refused:
        return Problem(n, NONFINITE, None)
    out = plant(t, X, ref, u_f, P, scenario.radius)
    x_next, ref_next, u_lead, d, U, at_limit = (np.asarray(o, dtype=float) for o in out)
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(u_lead))):
        return Problem(n, NONFINITE, None)
    if logged:
        store["X_log"][:, col] = X.ravel(order="F")
        store["u_leader"][:, col] = u_lead.ravel()
        store["d"][:, col] = d.ravel()
        # what the controllers saw: over ideal sensing and links, the true values
        store["l_seen"][:, col] = store["l"][:, col]
        store["psi_seen"][:, col] = store["psi"][:, col]
        store["x_seen"][:, col] = X[:, 1:].ravel(order="F")
        lead = np.vstack([X[:, list(leader_index)], U_prev[:, list(leader_index)]])
        store["leader_seen"][:, col] = lead.ravel(order="F")
        store["u_plant"][:, col] = U.ravel(order="F")
        store["at_limit"][:, col] = at_limit.ravel()
    speed = np.sqrt(X[3] * X[3] + X[4] * X[4])
    if np.any(speed > limit):
        j = int(np.argmax(speed > limit))
        return Problem(n, SPEED, j, speed=float(speed[j]))
    X[:, :] = x_next.reshape(X.shape, order="F")
    ref[:] = ref_next.ravel()
    U_prev[:, :] = U.reshape(U_prev.shape, order="F")
    return None

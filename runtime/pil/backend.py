"""``formation simulate --backend pil``: every follower's controller on the target.

Per controller period ``n`` (``t = n T``), as in the C backend's loop
(``templates/csim/driver.c.jinja``):

1. what every follower sees (:mod:`runtime.sim.views`: the measured states under the
   scenario's ``[sensing]`` noise, the reference robots' messages ``[X + e, U_prev]``
   over its ``[communication]`` link with its delay and losses);
2. one ``S`` frame per follower (:mod:`runtime.pil.protocol`): its reference robots'
   states as seen (one for l-psi, two for l-l; poses only at order 1), its own,
   ``x^d`` and the reference robots' inputs as received, rounded to the firmware's
   real; the target runs ``fsmc_step`` (eq. 11-21) on that follower's
   ``fsmc_controller`` and answers ``u``, the return code, ``l, psi`` (``l_ik, l_jk``
   for l-l) as seen, ``s, d_hat`` and ``||Theta_q||``. A team with followers of both
   schemes runs two targets, one firmware per scheme's model (:class:`Group`);
3. the plant on the host: the C backend's plant Function
   (:func:`runtime.team.step.team_plant_function`: the leader's tracker, the inputs bounded
   at the plant (``[actuators]``), the true d of eq. 8, RK4 of eq. 3 or eq. 1),
   called through the narrow interface
   ``plant(t, X, ref, u_f, P, r) -> X_next, ref_next, u_leader, d, U, at_limit``.

The log's ``l, psi`` are the true ones (computed here in double where what a follower
sees may differ), its ``*_seen`` what the controllers saw. The run stops like the other
backends (:func:`runtime.team.step.chunk_problem` on every period's log column: ``l <= r``,
a controller that saw ``l <= r``, the l-l singular set, a refusal or a non-finite
value, a robot over the speed limit, Ctrl-C), keeping the log of the periods before; a
failure of the link (:class:`~runtime.pil.target.LinkError`: a lost, garbled or refused
frame, a hung or crashed target) ends it the same way, with one line saying what.
"""

from __future__ import annotations

import dataclasses
import shlex
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.base.paths import display_path
from runtime.control.sliding_mode import VARIANTS
from runtime.fsmc.defaults import controller_defaults
from runtime.fsmc.model import controller_model
from runtime.model.functions import ModelFunctions, SchemeFunctions, as_scheme_functions
from runtime.pil import protocol
from runtime.pil.firmware import Firmware, built_firmware
from runtime.pil.machines import DEFAULT, MACHINES
from runtime.pil.target import REPLY_TIMEOUT, LinkError, Target, qemu_command
from runtime.scenario.spec import SCENARIO_DIR, Scenario
from runtime.sim.plan import RunPlan
from runtime.sim.recording import Ending, Recording
from runtime.sim.views import Views
from runtime.team.log import row_counts
from runtime.team.step import chunk_problem
from runtime.team.stops import NONFINITE, Problem, Stop

#: Targets of the PIL backend: an emulated board, or the host twin of the firmware.
TARGETS = (*MACHINES, "host")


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


def rerun_command(scenario: Scenario, target: str, real: str) -> str:
    """The ``formation simulate`` command the firmware records as its maker, each word
    shell-quoted: the scenario by its shipped name, or by its file when it is not the
    shipped one of that name."""
    shipped = SCENARIO_DIR / f"{scenario.name}.toml"
    source = Path(scenario.source) if scenario.source else shipped
    same = source.exists() and shipped.exists() and source.resolve() == shipped.resolve()
    named = scenario.name if same or not scenario.source else display_path(source)
    words = ["formation", "simulate", named, "--backend", "pil", "--target", target]
    return shlex.join([*words, "--real", real])


def firmware_for(
    scenario: Scenario,
    funcs: ModelFunctions | SchemeFunctions,
    target: str = DEFAULT,
    real: str = "float",
) -> Firmware:
    """The firmware of the controller of ``funcs`` (any scheme and order) with this
    scenario's controller defaults (its l-l FIS for an l-l model) for board ``target`` in
    ``real`` (built or cached)."""
    fns = controller_model(funcs)
    return built_firmware(
        fns,
        controller_defaults(scenario, ll=fns.scheme.ll),
        rerun_command(scenario, target, real),
        target,
        real,
    )


@dataclass
class Group:
    """The followers of one scheme and the target that runs their controllers."""

    scheme: str  # "l-psi" or "l-l"
    funcs: SchemeFunctions
    followers: tuple[int, ...]  # the team's follower indices, in the target's order
    link: Link
    layout: protocol.StepLayout  # where the step frame's arrays sit
    target: Target | None = None


def groups_of(plan: RunPlan, link: Link | Mapping[str, Link] | None) -> list[Group]:
    """The plan's followers by scheme, each group with its link: ``link`` (a team of one
    scheme), ``link[scheme]``, or the firmware of the plan's board (``plan.target``,
    default :data:`DEFAULT`) in its real type (``plan.real``, default float)."""
    sc = plan.scenario
    second = sc.second_leader_indices()
    if isinstance(link, Link) and len({bool(j >= 0) for j in second}) > 1:
        raise FormationError(
            f"scenario {sc.name!r} mixes l-psi and l-l followers: give one link per scheme "
            "({'l-psi': ..., 'l-l': ...}), each with its model's firmware"
        )
    out = []
    for scheme in ("l-psi", "l-l"):
        members = tuple(f for f, j in enumerate(second) if (j >= 0) == (scheme == "l-l"))
        if not members:
            continue
        funcs = plan.models.of(scheme)
        if scheme == "l-psi" and plan.paper is not None:
            funcs = as_scheme_functions(plan.paper)
        if isinstance(link, Link):
            this = link
        elif link is not None and scheme in link:
            this = link[scheme]
        else:
            board, real = plan.target or DEFAULT, plan.real or "float"
            this = Link(firmware_for(sc, funcs, board, real))
        layout = protocol.step_layout(2 if scheme == "l-l" else 1, 6 if funcs.order == 2 else 3)
        out.append(Group(scheme, funcs, members, this, layout))
    return out


def run(
    plan: RunPlan,
    rec: Recording,
    link: Link | Mapping[str, Link] | None = None,
    on_target: Callable[[Target], None] | None = None,
) -> Ending:
    """The plan's run with the controllers on the target(s); fills ``rec.store`` like the
    other backends and polls ``rec`` for Ctrl-C every period. A failed link ends the run
    with its stop. ``on_target`` is called with each target before it is closed (its
    statistics). ``link``: how to start the target of each scheme (:func:`groups_of`)."""
    scenario, variant = plan.scenario, plan.variant
    groups = groups_of(plan, link)
    T = scenario.controller_period
    loop = _Loop(plan, groups)
    done = 0
    try:
        for g in groups:
            g.target = g.link.start()
    except LinkError as exc:
        _close(groups)
        return Ending(0, stop=Stop(str(exc), 0.0, None))
    try:
        for g in groups:
            assert g.target is not None
            _start(g.target, variant, len(g.followers))
        while done < plan.n_periods:
            problem = loop.period(done, rec)
            if problem is not None:
                return Ending(done, problem)
            done += 1
            if done % 64 == 0:
                rec.update(done)
            stopped = rec.interrupted(done)
            if stopped is not None:
                return stopped
        if on_target is not None:
            for g in groups:
                assert g.target is not None
                on_target(g.target)
        if not np.all(np.isfinite(loop.X)):
            return Ending(done, Problem(done, NONFINITE, None))
    except LinkError as exc:
        return Ending(done, stop=Stop(str(exc), done * T, None))
    finally:
        _close(groups)
    return Ending(done)


def _close(groups: list[Group]) -> None:
    for g in groups:
        if g.target is not None:
            g.target.close()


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


def _args(f: ca.Function, refs: list[np.ndarray], follower: np.ndarray, r: float) -> list:
    """A generated function's arguments (by input name) from the reference robots' and
    the follower's 6-entry states."""
    slots = {"q_k": follower[0:3], "dq_k": follower[3:6], "r": np.array([r])}
    for name, state in zip("ij", refs, strict=False):
        slots[f"q_{name}"], slots[f"dq_{name}"] = state[0:3], state[3:6]
    return [slots[f.name_in(i)] for i in range(f.n_in())]


class _Loop:
    """The host's part of a PIL run's periods: the views, the frames, the plant, the log
    column of every period."""

    def __init__(self, plan: RunPlan, groups: list[Group]) -> None:
        sc, lay = plan.scenario, plan.layout
        self.plan, self.groups, self.sc, self.lay = plan, groups, sc, lay
        self.plant = plan.team_plant()
        self.P = plan.robot_parameters
        self.X = np.array(plan.X0, dtype=float)
        self.ref = np.array(sc.leader.pose, dtype=float)
        self.U_prev = np.zeros((2, lay.n_robots))
        self.desired = np.asarray(sc.desired(), dtype=float)
        self.views = Views(lay, sc.streams(), self.X)
        self.differ = lay.views_differ
        self.second = sc.second_leader_indices()
        self.counts = row_counts(lay.n_robots, lay.n_followers)
        self.scheme_of = {f: g for g in groups for f in g.followers}

    def _refs(self, f: int) -> list[int]:
        j = int(self.second[f])
        return [self.lay.leader_index[f], *([j] if j >= 0 else [])]

    def _relative(self, f: int, refs: list[np.ndarray], follower: np.ndarray) -> np.ndarray:
        """``[l, psi]`` (``[l_ik, l_jk]``) of follower ``f`` from these states, in double."""
        rs = self.scheme_of[f].funcs.relative_state
        out = rs(*_args(rs, refs, follower, self.sc.radius))
        return np.array([float(out[0]), float(out[1])])

    def period(self, n: int, rec: Recording) -> Problem | None:
        """Period ``n`` (module docstring); the problem that stops the run at ``n``."""
        sc, lay, X = self.sc, self.lay, self.X
        F = lay.n_followers
        seen = self.views.sense(n, X, self.U_prev)
        col = {name: np.full((k, 1), np.nan) for name, k in self.counts.items()}
        for g in self.groups:
            target = g.target
            assert target is not None
            size = g.layout.state_size
            frames = []
            for slot, f in enumerate(g.followers):
                msgs = [self.views.view(f, j) for j in self._refs(f)]
                reals = np.concatenate(
                    [
                        *(m[:size] for m in msgs),
                        seen[:size, f + 1],
                        self.desired[f],
                        *(m[6:8] for m in msgs),
                    ]
                )
                frames.append(protocol.step_request(slot, reals, target.real_format))
            target.send(b"".join(frames))
        u_f = np.zeros((2, F))
        for g in self.groups:
            target = g.target
            assert target is not None
            for f in g.followers:
                rc, vals = protocol.step_reply(target.receive(), target.real_format)
                msgs = [self.views.view(f, j) for j in self._refs(f)]
                if rc == 0:
                    u_f[:, f] = vals[0:2]
                    col["u"][2 * f : 2 * f + 2, 0] = vals[0:2]
                    col["s"][2 * f : 2 * f + 2, 0] = vals[4:6]
                    col["d_hat"][2 * f : 2 * f + 2, 0] = vals[6:8]
                    col["theta_norm"][2 * f : 2 * f + 2, 0] = vals[8:10]
                    seen_rel = np.array(vals[2:4])
                else:  # what the controller refused to act on, in double
                    seen_rel = self._relative(f, msgs, seen[:, f + 1])
                col["l_seen"][f, 0], col["psi_seen"][f, 0] = seen_rel
                if self.differ:
                    truth = self._relative(f, [X[:, j] for j in self._refs(f)], X[:, f + 1])
                else:
                    truth = seen_rel
                col["l"][f, 0], col["psi"][f, 0] = truth
                col["x_seen"][6 * f : 6 * f + 6, 0] = seen[:, f + 1]
                col["leader_seen"][8 * f : 8 * f + 8, 0] = msgs[0]
        t = n * sc.controller_period
        out = self.plant(t, X, self.ref, u_f, self.P, sc.radius)
        x_next, ref_next, u_lead, d, U, at_limit = (np.asarray(o, dtype=float) for o in out)
        col["X_log"][:, 0] = X.ravel(order="F")
        col["u_leader"][:, 0] = u_lead.ravel()
        col["d"][:, 0] = d.ravel()
        col["u_plant"][:, 0] = U.ravel(order="F")
        col["at_limit"][:, 0] = at_limit.ravel()
        bad = chunk_problem(col, sc)
        if bad is not None:
            return dataclasses.replace(bad, period=n)
        rec.keep(col, n, 1)
        X[:, :] = x_next.reshape(X.shape, order="F")
        self.ref[:] = ref_next.ravel()
        self.U_prev[:, :] = U.reshape(self.U_prev.shape, order="F")
        return None

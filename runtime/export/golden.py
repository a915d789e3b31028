"""Golden vectors: controller inputs and the reference's outputs, step by step.

Golden vectors. :func:`golden_vectors` feeds a sequence of (leader, follower,
desired) states through :func:`~runtime.export.reference.fsmc_reference_step` (the
Python backend's controller step, eq. 11-21, behind the error checks of
``fsmc_step``). Where the sequence comes from is one function, :data:`GOLDEN_SOURCE`:
:func:`open_loop_inputs`, a smooth synthetic trajectory pair on the line-circle
reference whose relative state (eq. 4-6) is designed. :func:`closed_loop_inputs`
gives the same form from a closed-loop run (the replay tests use it).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from runtime.base.errors import FormationError
from runtime.ccode.reals import SIGN_MARGIN
from runtime.control import fuzzy
from runtime.control.leader import Reference, reference_step_function
from runtime.control.truncation import window_gap
from runtime.export.reference import fsmc_reference_step
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import ControllerModel, scheme_of
from runtime.scenario.spec import Scenario


@dataclass(frozen=True)
class GoldenInputs:
    """A sequence of controller inputs: ``leader`` ``(N, n_refs * size)`` the reference
    robots' states one after the other and ``follower`` ``(N, size)`` its own (``size``
    6: ``[x, y, theta, xdot, ydot, thetadot]``; 3 at order 1: the pose), ``desired``
    ``(N, 2)`` ``[l^d, psi^d]`` (``[l_ik^d, l_jk^d]``), ``leader_input``
    ``(N, 2 n_refs)`` the reference robots' inputs as received (zeros when not given)."""

    leader: np.ndarray
    follower: np.ndarray
    desired: np.ndarray
    description: str
    leader_input: np.ndarray | None = None

    @property
    def leader_inputs(self) -> np.ndarray:
        """``leader_input``, or zeros ``(N, 2)`` (``(N, 2 n)`` for ``n`` reference robots)."""
        if self.leader_input is None:
            n_refs = self.leader.shape[1] // self.follower.shape[1]
            return np.zeros((self.n_steps, 2 * n_refs))
        return np.asarray(self.leader_input, dtype=float)

    @property
    def n_steps(self) -> int:
        return int(self.leader.shape[0])


def open_loop_inputs(scenario: Scenario, n_steps: int) -> GoldenInputs:
    """A smooth synthetic (leader, follower) pair, no feedback (:data:`GOLDEN_SOURCE`).

    The leader moves on the scenario's reference unicycle (line-circle: v = 0.5,
    w = 1) as the simulator integrates it (:func:`runtime.control.leader.reference_step_function`,
    one RK4 step of eq. 1 per period), its rates those of eq. (1). The follower is placed
    by the relative state it should show, ``l(t) = l^d + 0.12 + 0.06 sin(1.7 t + 0.2)``,
    ``psi(t) = psi^d + 0.5 cos(1.1 t)``, heading ``theta_1 + 0.3 sin(0.9 t + 0.4)``,
    with its rates by the chain rule (so the relative rates are exact). The
    desired state is the scenario's first follower's; from step ``N / 2`` on
    ``psi^d`` is turned by ``pi - 0.2`` (and ``l^d`` raised by 0.05), so the
    wrapped psi error crosses ``+-pi``.
    """
    if n_steps < 2:
        raise ValueError("need at least 2 steps")
    T = float(scenario.controller_period)
    r = float(scenario.radius)
    ref: Reference = scenario.leader.reference
    t = np.arange(n_steps) * T
    pose = _reference_poses(ref, T, n_steps)
    v = np.asarray(ref.v.value(t), dtype=float) * np.ones_like(t)
    w = np.asarray(ref.w.value(t), dtype=float) * np.ones_like(t)
    th_i = pose[:, 2]
    leader = np.column_stack([pose, v * np.cos(th_i), v * np.sin(th_i), w])

    l_d, psi_d = scenario.followers[0].desired
    desired = np.tile([l_d, psi_d], (n_steps, 1))
    half = n_steps // 2
    desired[half:] = [l_d + 0.05, psi_d + math.pi - 0.2]

    ell = l_d + 0.12 + 0.06 * np.sin(1.7 * t + 0.2)
    dell = 0.06 * 1.7 * np.cos(1.7 * t + 0.2)
    psi = psi_d + 0.5 * np.cos(1.1 * t)
    dpsi = -0.5 * 1.1 * np.sin(1.1 * t)
    th_k = th_i + 0.3 * np.sin(0.9 * t + 0.4)
    dth_k = w + 0.3 * 0.9 * np.cos(0.9 * t + 0.4)
    phi = psi + th_i
    dphi = dpsi + w
    castor = leader[:, :2] + ell[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])
    dcastor = (
        leader[:, 3:5]
        + dell[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])
        + (ell * dphi)[:, None] * np.column_stack([-np.sin(phi), np.cos(phi)])
    )
    centre = castor - r * np.column_stack([np.cos(th_k), np.sin(th_k)])
    dcentre = dcastor - (r * dth_k)[:, None] * np.column_stack([-np.sin(th_k), np.cos(th_k)])
    follower = np.column_stack([centre, th_k, dcentre, dth_k])
    return GoldenInputs(
        leader, follower, desired, f"open loop on the {scenario.name} reference, {n_steps} steps"
    )


def _reference_poses(ref: Reference, T: float, n_steps: int) -> np.ndarray:
    """The reference pose at ``t = n T`` for ``n < n_steps``, from ``ref.pose0`` at 0."""
    step = reference_step_function(ref, T)
    poses = np.empty((n_steps, 3))
    pose = np.array(ref.pose0, dtype=float)
    for n in range(n_steps):
        poses[n] = pose
        pose = np.asarray(step(n * T, pose), dtype=float).ravel()
    return poses


def closed_loop_inputs(
    scenario: Scenario,
    n_steps: int,
    follower: int | None = None,
    fns: ControllerModel | None = None,
) -> GoldenInputs:
    """The controller's inputs of each period of a closed-loop run of
    :func:`runtime.sim.simulate.simulate` (the scenario's variant, uncertainties,
    disturbances, ``[sensing]`` noise, ``[communication]`` delays and losses,
    ``[actuators]`` bounds), ``n_steps`` controller periods, of follower index
    ``follower`` (default: the first follower of the scheme of ``fns``, else 0): what it
    saw (:class:`runtime.sim.views.Views` over the logged states and applied inputs),
    ``leader`` its reference robots' states as received one after the other, each (like
    ``follower``) the pose and, at order 2, the rates, ``leader_input`` their inputs as
    received: the rows of ``fsmc_step``'s ``leader[]``, ``follower[]`` and
    ``leader_input[]``. :func:`fsmc_reference_step` on them gives the simulator's logged
    ``u`` bit for bit (tested)."""
    from runtime.model.loader import load_model
    from runtime.sim.simulate import simulate, with_overrides  # the simulator only when asked
    from runtime.sim.views import Views
    from runtime.team.layout import team_layout

    second = scenario.second_leader_indices()
    if follower is None:
        ll = fns is not None and fns.scheme.ll
        fs = [k for k, j in enumerate(second) if (j >= 0) == ll]
        if not fs:
            scheme = "l-l" if ll else "l-psi"
            model = fns.model if fns is not None else scenario.model
            raise FormationError(
                f"scenario {scenario.name!r} has no follower of the {scheme} scheme, which "
                f"the golden run of model {model!r} needs"
                + ("; give a scenario with leader = [i, j], e.g. ll-triangle" if ll else "")
            )
        follower = fs[0]
    f = follower
    T = float(scenario.controller_period)
    run = simulate(
        with_overrides(scenario, duration=n_steps * T),
        scenario.controller.variant,
        progress=False,
    )
    log = run.log
    if log.n_samples < n_steps:
        raise FormationError(f"the closed-loop run stopped early: {run.stop}")
    size = 6 if load_model(scenario.model).functions.order == 2 else 3
    refs = [int(log.leader_index[f]), *([int(second[f])] if second[f] >= 0 else [])]
    states = log.states
    applied = log.u_plant  # the applied inputs; None: the commanded ones (ideal actuators)
    if applied is None:
        applied = np.concatenate([log.u_leader[:, None, :], log.u], axis=1)
    views = Views(team_layout(scenario), scenario.streams(), states[0].T)
    leader = np.zeros((n_steps, size * len(refs)))
    leader_input = np.zeros((n_steps, 2 * len(refs)))
    own = np.zeros((n_steps, size))
    U_prev = np.zeros((2, states.shape[1]))
    for k in range(n_steps):
        seen = views.sense(k, states[k].T, U_prev)
        msgs = [views.view(f, j) for j in refs]
        leader[k] = np.concatenate([m[:size] for m in msgs])
        leader_input[k] = np.concatenate([m[6:8] for m in msgs])
        own[k] = seen[:size, f + 1]
        U_prev = applied[k].T
    return GoldenInputs(
        leader,
        own,
        np.tile(log.desired[f], (n_steps, 1)),
        f"closed loop {scenario.name}, follower {scenario.followers[f].id}, {n_steps} steps",
        leader_input,
    )


#: The source of the golden inputs: ``(scenario, n_steps) -> GoldenInputs``.
#: :func:`closed_loop_inputs` (the simulator's closed-loop run) is the drop-in
#: alternative; the default stays open loop: independent of the simulator, and its
#: psi error crosses +-pi.
GOLDEN_SOURCE: Callable[[Scenario, int], GoldenInputs] = open_loop_inputs


#: The smallest gap between two compared membership exponents (runtime.control.truncation
#: window_gap) at which a truncated controller in ``real`` keeps the double reference's
#: levels for sure.
WINDOW_MARGIN = {"double": 1e-12, "float": 1e-4}


@dataclass(frozen=True)
class Golden:
    """Golden vectors: the inputs and, per step, the code, ``u``, ``s``, ``d_hat``; the
    final Theta; ``check[n]`` is False where a sign variant's ``|s_q|`` is under the
    margin of ``real`` (u is then left to rounding and not compared); with a truncated
    compensator (``[fuzzy] truncate``) also where the kept levels are a choice within
    :data:`WINDOW_MARGIN` of ``real`` (``window_gap``: another real type may keep other
    levels there; it would then adapt other rules of Theta, which later steps would show)."""

    inputs: GoldenInputs
    variant: str
    codes: np.ndarray
    u: np.ndarray
    s: np.ndarray
    d_hat: np.ndarray
    theta: np.ndarray
    window_gap: np.ndarray | None = None

    def check(self, real: str) -> np.ndarray:
        ok = self.codes == 0
        if self.window_gap is not None:
            ok = ok & (self.window_gap > WINDOW_MARGIN[real])
        if self.variant == "ra-smc-sat":
            return ok
        return ok & (np.min(np.abs(self.s), axis=1) > SIGN_MARGIN[real])


def golden_vectors(
    defaults: ControllerDefaults,
    fns: ControllerModel,
    n_steps: int,
    *,
    variant: str | None = None,
    source: Callable[[Scenario, int], GoldenInputs] | None = None,
) -> Golden:
    """Run :func:`fsmc_reference_step` over ``source(scenario, n_steps)`` from Theta = 0.

    For an l-l or first-order model the default source is
    :func:`closed_loop_inputs` (the Python backend's closed loop of the model)."""
    if variant is not None:
        defaults = ControllerDefaults(
            defaults.controller.with_variant(variant),
            defaults.fuzzy,
            defaults.period,
            defaults.radius,
            defaults.scenario,
        )
    extended = scheme_of(fns.relative_state).extended
    step = fsmc_reference_step
    if source is not None:
        inputs = source(defaults.scenario, n_steps)
    elif extended:
        inputs = closed_loop_inputs(defaults.scenario, n_steps, fns=fns)
    else:
        inputs = GOLDEN_SOURCE(defaults.scenario, n_steps)
    gaps = None
    if defaults.fuzzy.truncated and not extended:
        inputs, gaps = _after_last_tie(inputs, defaults, fns)
    n = inputs.n_steps
    theta = fuzzy.initial_theta(defaults.fuzzy)
    codes = np.zeros(n, dtype=int)
    u, s, dh = np.full((n, 2), np.nan), np.full((n, 2), np.nan), np.full((n, 2), np.nan)
    ui = inputs.leader_inputs
    for k in range(n):
        res = step(
            inputs.leader[k], inputs.follower[k], inputs.desired[k], theta, defaults, fns, ui[k]
        )
        codes[k] = res.code
        if res.code == 0:
            u[k], s[k], dh[k] = res.u, res.s, res.d_hat
        theta = res.theta
    return Golden(inputs, defaults.controller.variant, codes, u, s, dh, theta, gaps)


def _window_gaps(
    inputs: GoldenInputs, defaults: ControllerDefaults, fns: ControllerModel
) -> np.ndarray:
    """Per step, :func:`~runtime.control.truncation.window_gap` of the l-psi FIS input
    ``[l, psi_a, dl, dpsi]`` (``inf`` where the relative state is not finite)."""
    gaps = np.full(inputs.n_steps, np.inf)
    for k in range(inputs.n_steps):
        rel = np.asarray(fns.relative(inputs.leader[k], inputs.follower[k], defaults.radius))
        if not np.all(np.isfinite(rel[:4])):
            continue
        psi_a = float(rel[1])
        if defaults.fuzzy.psi_input == "continuous":
            turns = math.ceil((psi_a - float(inputs.desired[k][1]) - math.pi) / (2 * math.pi))
            psi_a = psi_a - 2 * math.pi * turns
        gaps[k] = window_gap(defaults.fuzzy, np.array([rel[0], psi_a, rel[2], rel[3]]))
    return gaps


def _after_last_tie(
    inputs: GoldenInputs, defaults: ControllerDefaults, fns: ControllerModel
) -> tuple[GoldenInputs, np.ndarray]:
    """A truncated controller's golden inputs from the step after the last near-tie of its
    kept levels (``window_gap <= WINDOW_MARGIN["float"]``) when that leaves at least half
    of them, so that a float or double build keeps the reference's levels at every step
    from Theta = 0 (a run from rest starts at such a tie: ``dl = dpsi = 0`` is a centre);
    else unchanged (then :meth:`Golden.check` leaves the near-ties out). With the gaps."""
    gaps = _window_gaps(inputs, defaults, fns)
    ties = np.flatnonzero(gaps <= WINDOW_MARGIN["float"])
    start = int(ties[-1]) + 1 if ties.size else 0
    if start == 0 or start > inputs.n_steps // 2:
        return inputs, gaps
    cut = slice(start, None)
    ui = None if inputs.leader_input is None else np.asarray(inputs.leader_input)[cut]
    trimmed = GoldenInputs(
        inputs.leader[cut],
        inputs.follower[cut],
        inputs.desired[cut],
        f"{inputs.description}, from step {start} (after the kept levels' last near-tie)",
        ui,
    )
    return trimmed, gaps[cut]

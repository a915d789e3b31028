"""The controller FMU's variables: one follower's ``fsmc_step`` (eq. 4-7, 11-21).

Inputs: the follower's measured state, its reference robots' states and inputs (the
leader's, or robots i and j of the l-l scheme) and the desired formation; outputs: u
(eq. 20), the sliding variables s (eq. 16), the relative state (eq. 4-6), d_hat (eq.
13) and ``status``, the code ``fsmc_step`` returned (:data:`runtime.fsmc.codes.CODES`).
Parameters: the gains of eq. 16, 20 and 21, the boundary layer, the adaptation law
and its settings (sigma, bound) and Theta's initial value (tunable); the variant, how
psi enters the FIS, the memberships of eq. 12, the controller period T and the radius r
(fixed). Their start values are the scenario's (:func:`runtime.fsmc.defaults.controller_defaults`);
the inputs start with the scenario's first follower of this scheme and its reference
robots at rest at their initial poses, so the FMU steps with its defaults.
"""

from __future__ import annotations

import sys

from runtime.control import fuzzy
from runtime.control.sliding_mode import ADAPTATION_LAWS, VARIANTS
from runtime.export.fmu.variables import Group, Layout
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import ControllerScheme

#: Smallest positive normal double: the lower end of the gains' ranges (``fsmc_init``
#: refuses subnormal gains).
POSITIVE = sys.float_info.min


def _example_inputs(defaults: ControllerDefaults, sch: ControllerScheme) -> tuple[list, list, list]:
    """Reference robots' states, the follower's state and desired state of the scenario's
    first follower of this scheme, at rest at their initial poses."""
    sc = defaults.scenario
    scheme = "l-l" if sch.ll else "l-psi"
    rest = [0.0, 0.0, 0.0] if sch.order == 2 else []
    poses = {sc.leader.id: sc.leader.pose} | {f.id: f.pose for f in sc.followers}
    follower = next((f for f in sc.followers if f.scheme == scheme), None)
    if follower is None:  # no follower of this scheme: one at the desired offset is not known
        refs = [list(sc.leader.pose) + rest] * sch.n_refs
        return [x for r in refs for x in r], [0.0] * sch.state_size, [1.0, 0.0]
    ids = [follower.leader] + ([follower.leader_j] if follower.leader_j is not None else [])
    leader = [x for i in ids for x in (*poses[i], *rest)]
    return leader, [*follower.pose, *rest], [float(v) for v in follower.desired]


def controller_layout(defaults: ControllerDefaults, sch: ControllerScheme) -> Layout:
    """The controller FMU's variables for ``defaults`` (a scenario's gains) and scheme."""
    cc, fz = defaults.controller, defaults.fuzzy
    m, k = fz.n_inputs, fz.n_levels
    n_ref = sch.n_refs * sch.state_size
    leader, follower, desired = _example_inputs(defaults, sch)
    rel = ("l_ik", "l_jk") if sch.ll else ("l", "psi")
    state = "[x, y, theta, xdot, ydot, thetadot]" if sch.order == 2 else "[x, y, theta]"
    inputs = "[alpha, beta] (m/s^2, rad/s^2)" if sch.order == 2 else "[v, w] (m/s, rad/s)"
    refs = "robots i then j" if sch.ll else "the leader"
    gains = [
        ("lambda", cc.lam, "diag of lambda, eq. 16"),
        ("kappa", cc.kappa, "diag of kappa, eq. 20"),
        ("eta", cc.eta, "diag of eta, eq. 20"),
        ("gamma", cc.gamma, "Gamma_1, Gamma_2 of the adaptive law, eq. 21"),
    ]
    groups = [
        Group("time", "time", (), "independent", "simulation time [s]"),
        Group("leader", "leader", (n_ref,), "input",
              f"measured states {state} of {refs}, one after the other", leader),
        Group("follower", "follower", (sch.state_size,), "input",
              f"the follower's measured state {state}", follower),
        Group("desired", "desired", (2,), "input",
              "desired formation [l_ik^d, l_jk^d]" if sch.ll else "desired formation [l^d, psi^d]",
              desired),
        Group("leader_input", "leader_input", (2 * sch.n_refs,), "input",
              f"inputs {inputs} of {refs} as received (the previous period's)",
              [0.0] * (2 * sch.n_refs)),
        Group("u", "u", (2,), "output", f"the follower's input {inputs}, eq. 20"),
        Group("s", "s", (2,), "output", "sliding variables, eq. 16"),
        Group("rel", rel[0], (), "output", f"{rel[0]} of the relative state, eq. 4"),
        Group("rel2", rel[1], (), "output", f"{rel[1]} of the relative state, eq. 4-6"),
        Group("d_hat", "d_hat", (2,), "output", "estimate of d used in u (eq. 13)"),
        *(Group(key, key, (2,), "tunable", doc, [float(x) for x in v], low=POSITIVE)
          for key, v, doc in gains),
        Group("boundary", "boundary", (), "tunable", "boundary-layer width of ra-smc-sat",
              [cc.boundary], low=POSITIVE),
        Group("sigma", "sigma", (), "tunable", "leakage of the sigma adaptation law",
              [cc.sigma], low=0.0),
        Group("bound", "bound", (), "tunable", "ball |Theta_q| <= bound of the projection law",
              [cc.bound], low=0.0),
        Group("theta0", "Theta0", (fz.n_rules, 2), "tunable",
              "Theta (eq. 13), rule-major; its initial value, and set during the run it "
              "replaces that entry of Theta", [0.0] * (2 * fz.n_rules)),
        Group("period", "T", (), "fixed", "controller period [s] (the step size)",
              [defaults.period], low=POSITIVE),
        Group("radius", "radius", (), "fixed", "robot radius r = castor offset [m]",
              [defaults.radius], low=POSITIVE),
        Group("centres", "centres", (m, k), "fixed", "Gaussian centres c_p, eq. 12",
              [float(x) for x in fz.centre_array().ravel()]),
        Group("widths", "widths", (m, k), "fixed", "Gaussian widths o_p, eq. 12",
              [float(x) for x in fz.width_array().ravel()], low=POSITIVE),
        Group("status", "status", (), "output",
              "the code fsmc_step returned (0: FSMC_OK)", integer=True),
        Group("variant", "variant", (), "fixed",
              "controller variant: " + ", ".join(f"{i} {v}" for i, v in enumerate(VARIANTS)),
              [VARIANTS.index(cc.variant)], 0, len(VARIANTS) - 1, integer=True),
        Group("adaptation", "adaptation", (), "tunable",
              "law of Theta: " + ", ".join(f"{i} {a}" for i, a in enumerate(ADAPTATION_LAWS)),
              [ADAPTATION_LAWS.index(cc.adaptation)], 0, len(ADAPTATION_LAWS) - 1,
              integer=True),
        Group("psi_input", "psi_input", (), "fixed",
              "the FIS's psi input: "
              + ", ".join(f"{i} {p}" for i, p in enumerate(fuzzy.PSI_INPUTS)),
              [fuzzy.PSI_INPUTS.index(fz.psi_input)], 0, len(fuzzy.PSI_INPUTS) - 1,
              integer=True),
    ]  # fmt: skip
    return Layout(tuple(groups))

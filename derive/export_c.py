"""Embedded C export of the complete follower controller (paper eq. 11-21).

``formation export-c`` writes a self-contained C99 library for one model of
``generated/<model>/``: the leader-relative state (eq. 4-6) and ``G^{-1}`` (eq. 7)
as CasADi-generated C, and the controller of :mod:`runtime.sliding_mode` and
:mod:`runtime.fuzzy` rendered from ``templates/fsmc_*.jinja``:

- fuzzy basis ``xi`` (eq. 11-12): the per-input max-shifted softmax of the
  Gaussian exponents, then the Kronecker product of the per-input vectors,
  first input slowest, as loops over fixed-size arrays. The last factor is
  applied on the fly (``xi_l = head[l / K] * n_4[l % K]``), so only
  ``K^3`` partial products are stored, on the stack;
- ``d_hat = Theta^T xi`` (eq. 13), the sliding surface (eq. 16, psi error
  wrapped to ``(-pi, pi]``), the law (eq. 20) with ``sign`` or ``sat``;
- the adaptive law (eq. 21) discretised exactly as
  :func:`runtime.sliding_mode.controller_step`: ``u_n`` with ``Theta_n``, then
  ``Theta_{n+1} = Theta_n + T * (xi * (s_q / Gamma_q))``.

Every operation is written in the order NumPy evaluates it, so the double
build reproduces the Python runtime to rounding (tested to 1e-9).

Model C. CasADi's C of the two functions the controller needs is regenerated,
for either real type, from ``generated/<model>/casadi/*.casadi`` through the
project's generator (:func:`derive.codegen.casadi_c.casadi_c_sources`: CasADi's
CodeGenerator, then :func:`derive.codegen.c_polish.polish`, which makes the
float build compute in float). Its symbols carry the prefix ``fsmc_<model>_casadi``
so the export links next to ``generated/<model>/c``. It compiles clean with
``-Wconversion -Wdouble-promotion`` as it is; :func:`check_float_only` proves
the float sources use no double.

Golden vectors. :func:`golden_vectors` feeds a sequence of (leader, follower,
desired) states through :func:`reference_step` (the Python runtime plus the
error checks of ``fsmc_step``). Where the sequence comes from is one function,
:data:`GOLDEN_SOURCE` (today :func:`open_loop_inputs`, a smooth synthetic
trajectory pair on the line-circle reference; a closed-loop simulator can
replace it without touching anything else).
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from derive.c_build import CompileError, find_compiler
from derive.codegen.atomic_dir import replacing_dir
from derive.codegen.banner import banner, template_label
from derive.codegen.c_polish import c_real_literal, make_float, to_float32
from derive.codegen.casadi_c import casadi_c_sources
from derive.codegen.context import ModelNames
from derive.codegen.functions import c_identifier
from derive.templating import render
from runtime import fuzzy
from runtime.errors import FormationError
from runtime.leader import Reference, reference_trajectory
from runtime.paths import display_path, generated_dir
from runtime.scenario import Scenario, load_scenario
from runtime.sliding_mode import VARIANTS, ControllerConfig, controller_step

__all__ = [
    "CODES",
    "GOLDEN_SOURCE",
    "REALS",
    "ControllerDefaults",
    "ExportResult",
    "Golden",
    "GoldenInputs",
    "ModelFunctions",
    "StepResult",
    "check_float_only",
    "closed_loop_inputs",
    "controller_defaults",
    "export_c",
    "export_files",
    "golden_vectors",
    "load_model_functions",
    "make",
    "open_loop_inputs",
    "reference_step",
    "replay_text",
    "parse_replay",
    "struct_sizes",
    "warning_flags",
]

REALS = ("double", "float")

#: Return codes of ``fsmc_init`` / ``fsmc_step``: name -> (value, meaning).
CODES: dict[str, tuple[int, str]] = {
    "FSMC_OK": (0, "success: u written, Theta updated"),
    "FSMC_ERR_NULL": (1, "a pointer argument is NULL"),
    "FSMC_ERR_BAD_CONFIG": (
        2,
        "fsmc_init: a config field is out of range (unknown variant, a gain, width, period, "
        "radius or boundary not finite and > 0, a centre not finite); the controller is "
        "cleared and left uninitialised",
    ),
    "FSMC_ERR_NOT_INITIALISED": (3, "fsmc_step on a controller that fsmc_init did not accept"),
    "FSMC_ERR_NONFINITE_INPUT": (4, "a leader, follower or desired entry is NaN or +-inf"),
    "FSMC_ERR_TOO_CLOSE": (
        5,
        "l <= r: the follower's castor is within one radius of the leader's centre "
        "(coincident robots included); eq. (4)-(6) and G^-1 are not usable there",
    ),
    "FSMC_ERR_SINGULAR": (
        6,
        "G^-1 not finite or singular, or the computed u not finite (det G = r / l, so "
        "for l > r only overflow, e.g. of kappa s with extreme gains, gets here)",
    ),
    "FSMC_ERR_OVERFLOW": (
        7,
        "finite inputs whose relative state (l, psi, dl, dpsi) or fuzzy basis (an input "
        "beyond ~sqrt of the largest real) overflows the real type, or an adaptive update "
        "that would take |Theta| beyond half the largest real",
    ),
}

#: Variant names (runtime.sliding_mode.VARIANTS) -> C macro.
VARIANT_MACROS: dict[str, str] = {
    "ra-smc": "FSMC_VARIANT_RA_SMC",
    "smc": "FSMC_VARIANT_SMC",
    "ra-smc-sat": "FSMC_VARIANT_RA_SMC_SAT",
}

#: |s_q| below this leaves sign(s_q) to rounding: such steps are not compared for
#: the sign variants (u jumps by eta G^-1 there). Per real type.
SIGN_MARGIN = {"double": 1e-12, "float": 1e-4}
#: Equivalence tolerance of the C against the Python runtime, relative to
#: ``1 + |reference|`` (u per step; Theta relative to ``1 + max |Theta|``).
TOLERANCE = {"double": 1e-9, "float": 2e-3}
#: Steps of the golden sequence embedded in the self-test.
SELFTEST_STEPS = 250
#: Smallest magnitude written into data tables (below: 0, far under any tolerance).
_DATA_FLOOR = {"double": 1e-290, "float": 1e-30}

_MODEL_INPUTS = (("q_i", 3), ("dq_i", 3), ("q_k", 3), ("dq_k", 3), ("r", 1))
_ARG_EXPR = {
    "q_i": "leader",
    "dq_i": "leader + 3",
    "q_k": "follower",
    "dq_k": "follower + 3",
    "r": "&r",
}
_REL_OUTPUTS = ("l", "psi", "dl", "dpsi")
_FILES_TEMPLATES = {
    "fsmc_controller.h": ("fsmc_controller.h.jinja", "c"),
    "fsmc_controller.c": ("fsmc_controller.c.jinja", "c"),
    "fsmc_selftest.c": ("fsmc_selftest.c.jinja", "c"),
    "fsmc_selftest_data.h": ("fsmc_selftest_data.h.jinja", "c"),
    "fsmc_replay.c": ("fsmc_replay.c.jinja", "c"),
    "fsmc_bench.c": ("fsmc_bench.c.jinja", "c"),
    "fsmc_example.c": ("fsmc_example.c.jinja", "c"),
    "Makefile": ("fsmc_Makefile.jinja", "hash"),
    "CMakeLists.txt": ("fsmc_CMakeLists.txt.jinja", "hash"),
    "arm-none-eabi.cmake": ("fsmc_arm-none-eabi.cmake.jinja", "hash"),
    "README.md": ("fsmc_README.md.jinja", "markdown"),
}


def warning_flags(real: str) -> list[str]:
    """The strict flags every file of the export compiles clean with (both real types)."""
    _check_real(real)
    return [
        "-std=c99",
        "-pedantic",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-Wdouble-promotion",
        "-Wconversion",
        "-Wvla",
    ]


def _check_real(real: str) -> None:
    if real not in REALS:
        raise FormationError(f"real type must be one of {', '.join(REALS)}, not {real!r}")


# --------------------------------------------------------------------------- model


class ExportNames(ModelNames):
    """C names of the export's copy of CasADi's code: ``fsmc_<model>_casadi``."""

    @property
    def casadi_base(self) -> str:
        return f"fsmc_{c_identifier(self.model)}_casadi"


@dataclass(frozen=True)
class ModelFunctions:
    """The two generated functions the controller calls, loaded from ``generated/<model>/``."""

    model: str
    relative_state: ca.Function
    G_inv: ca.Function

    def relative(self, leader: np.ndarray, follower: np.ndarray, r: float) -> np.ndarray:
        """``[l, psi, dl, dpsi]`` (eq. 4-6) of states ``[x, y, theta, xdot, ydot, thetadot]``."""
        out = self.relative_state(*_model_args(leader, follower, r))
        names = [self.relative_state.name_out(i) for i in range(self.relative_state.n_out())]
        return np.array([float(out[names.index(n)]) for n in _REL_OUTPUTS])

    def g_inv(self, leader: np.ndarray, follower: np.ndarray, r: float) -> np.ndarray:
        """``G^{-1}`` (2 x 2) of eq. (7)."""
        out = self.G_inv(*_model_args(leader, follower, r))
        return np.array(out if not isinstance(out, list | tuple) else out[0], dtype=float)


def _model_args(leader: np.ndarray, follower: np.ndarray, r: float) -> list[np.ndarray]:
    leader = np.asarray(leader, dtype=float)
    follower = np.asarray(follower, dtype=float)
    return [leader[:3], leader[3:], follower[:3], follower[3:], np.array([r])]


def load_model_functions(model: str) -> ModelFunctions:
    """``relative_state`` and ``G_inv`` of ``generated/<model>/casadi``, signatures checked.

    The controller needs the l-psi scheme of order 2: both functions of
    ``(q_i[3], dq_i[3], q_k[3], dq_k[3], r)``, ``relative_state`` giving at least
    ``l, psi, dl, dpsi`` and ``G_inv`` one 2 x 2 matrix. Anything else (the l-l
    scheme, the kinematic model) is a :class:`FormationError`.
    """
    folder = generated_dir(model) / "casadi"
    if not folder.is_dir():
        raise FormationError(
            f"model {model!r}: {display_path(folder)} not found (run 'formation generate')"
        )
    loaded = {}
    for name in ("relative_state", "G_inv"):
        path = folder / f"{name}.casadi"
        if not path.is_file():
            raise FormationError(f"model {model!r}: {display_path(path)} not found")
        loaded[name] = ca.Function.load(str(path))
    for name, f in loaded.items():
        got = [(f.name_in(i), f.size_in(i)) for i in range(f.n_in())]
        want = [(n, (k, 1)) for n, k in _MODEL_INPUTS]
        if got != want:
            raise FormationError(
                f"model {model!r} does not fit the follower controller: {name} takes "
                f"{', '.join(n for n, _ in got)}, not q_i, dq_i, q_k, dq_k, r "
                "(the export needs the l-psi scheme of order 2)"
            )
    rs = loaded["relative_state"]
    outs = {rs.name_out(i): rs.size_out(i) for i in range(rs.n_out())}
    if any(outs.get(n) != (1, 1) for n in _REL_OUTPUTS):
        raise FormationError(
            f"model {model!r} does not fit the follower controller: relative_state gives "
            f"{', '.join(outs)}, not l, psi, dl, dpsi"
        )
    g = loaded["G_inv"]
    if g.n_out() != 1 or g.size_out(0) != (2, 2):
        raise FormationError(f"model {model!r}: G_inv must give one 2 x 2 matrix")
    return ModelFunctions(model, rs, g)


def model_c_sources(fns: ModelFunctions, real: str, source: str) -> dict[str, str]:
    """CasADi's C (file name -> text) of ``relative_state`` and ``G_inv`` for ``real``."""
    names = ExportNames(fns.model)
    tool = f"casadi.CodeGenerator {ca.__version__} and derive/codegen/c_polish.py"
    return casadi_c_sources(
        {"relative_state": fns.relative_state, "G_inv": fns.G_inv},
        ["relative_state", "G_inv"],
        names,
        real=real,
        banner=banner("c", source, tool),
    )


def model_c_sources_names(fns: ModelFunctions) -> tuple[str, str]:
    """The file names of :func:`model_c_sources`."""
    base = ExportNames(fns.model).casadi_base
    return f"{base}.c", f"{base}.h"


#: Files that run on the target: in a float export they must not use double.
FLOAT_ONLY_FILES = (
    "fsmc_controller.h", "fsmc_controller.c", "fsmc_example.c", "fsmc_selftest_data.h"
)


def check_float_only(text: str, what: str) -> None:
    """FormationError unless ``text`` (C) has no double type, literal or math call."""
    try:
        if make_float(text) != text:
            raise FormationError("an unsuffixed literal or a double math call is left")
    except FormationError as exc:
        raise FormationError(f"{what}: not float-only: {exc}") from None


# --------------------------------------------------------------------------- defaults


@dataclass(frozen=True)
class ControllerDefaults:
    """What ``fsmc_default_config`` returns: gains, memberships, period, radius, variant."""

    controller: ControllerConfig
    fuzzy: fuzzy.FuzzyConfig
    period: float
    radius: float
    scenario: Scenario

    @property
    def source(self) -> str:
        return f"scenario {self.scenario.name!r}"


def controller_defaults(scenario: Scenario) -> ControllerDefaults:
    """The scenario's controller and fuzzy config, controller period and radius."""
    if scenario.fuzzy.n_inputs != len(fuzzy.INPUT_NAMES):
        raise FormationError(f"the FIS needs {len(fuzzy.INPUT_NAMES)} inputs")
    return ControllerDefaults(
        scenario.controller,
        scenario.fuzzy,
        float(scenario.controller_period),
        float(scenario.radius),
        scenario,
    )


# --------------------------------------------------------------------------- reference


@dataclass(frozen=True)
class StepResult:
    """One step of :func:`reference_step`: the code ``fsmc_step`` returns, and on success
    ``u``, ``s``, ``d_hat`` and ``Theta_{n+1}`` (on an error ``theta`` is ``Theta_n``)."""

    code: int
    u: np.ndarray | None
    s: np.ndarray | None
    d_hat: np.ndarray | None
    theta: np.ndarray


def reference_step(
    leader: np.ndarray,
    follower: np.ndarray,
    desired: np.ndarray,
    theta: np.ndarray,
    defaults: ControllerDefaults,
    fns: ModelFunctions,
) -> StepResult:
    """``fsmc_step`` in Python (double): the checks of the C, then
    :func:`runtime.sliding_mode.controller_step` with the relative state and
    ``G^{-1}`` of the CasADi functions. The checks, in the C's order: non-finite
    input; ``l`` not finite (overflow); ``l <= r``; ``psi, dl, dpsi`` not finite;
    ``G^{-1}`` not finite or ``det = 0``; ``d_hat`` not finite (the basis
    overflowed); ``u`` not finite; the update of Theta beyond half the largest
    double."""
    code = CODES
    cfg = defaults.controller
    r = defaults.radius
    values = np.concatenate([np.ravel(leader), np.ravel(follower), np.ravel(desired)])
    if values.shape != (14,):
        raise ValueError("leader and follower need 6 entries, desired 2")

    def fail(name: str) -> StepResult:
        return StepResult(code[name][0], None, None, None, theta)

    if not np.all(np.isfinite(values)):
        return fail("FSMC_ERR_NONFINITE_INPUT")
    leader = np.asarray(leader, dtype=float)
    follower = np.asarray(follower, dtype=float)
    with np.errstate(all="ignore"):
        rel = fns.relative(leader, follower, r)
        if not math.isfinite(rel[0]):
            return fail("FSMC_ERR_OVERFLOW")
        if rel[0] <= r:
            return fail("FSMC_ERR_TOO_CLOSE")
        if not np.all(np.isfinite(rel[1:])):
            return fail("FSMC_ERR_OVERFLOW")
        g = fns.g_inv(leader, follower, r)
        det = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]
        if not (np.all(np.isfinite(g)) and math.isfinite(det) and det != 0.0):
            return fail("FSMC_ERR_SINGULAR")
        out = controller_step(
            rel[:2], rel[2:], np.asarray(desired, float), g, theta, defaults.period, cfg,
            defaults.fuzzy,
        )
        if cfg.compensated and not np.all(np.isfinite(out.d_hat)):
            return fail("FSMC_ERR_OVERFLOW")
        if not np.all(np.isfinite(out.u)):
            return fail("FSMC_ERR_SINGULAR")
        if cfg.compensated:
            inc = np.abs(defaults.period * (out.s / np.asarray(cfg.gamma)))
            amax = np.max(np.abs(theta), axis=0)
            if not np.all(amax + inc <= sys.float_info.max / 2):
                return fail("FSMC_ERR_OVERFLOW")
    return StepResult(0, out.u, out.s, out.d_hat, out.Theta_next)


# --------------------------------------------------------------------------- golden vectors


@dataclass(frozen=True)
class GoldenInputs:
    """A sequence of controller inputs: ``leader`` and ``follower`` ``(N, 6)`` states
    ``[x, y, theta, xdot, ydot, thetadot]``, ``desired`` ``(N, 2)`` ``[l^d, psi^d]``."""

    leader: np.ndarray
    follower: np.ndarray
    desired: np.ndarray
    description: str

    @property
    def n_steps(self) -> int:
        return int(self.leader.shape[0])


def open_loop_inputs(scenario: Scenario, n_steps: int) -> GoldenInputs:
    """A smooth synthetic (leader, follower) pair, no feedback (the golden source for now).

    The leader moves on the scenario's reference unicycle (line-circle: v = 0.5,
    w = 1), its rates those of eq. (1). The follower is placed by the relative
    state it should show, ``l(t) = l^d + 0.12 + 0.06 sin(1.7 t + 0.2)``,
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
    pose = reference_trajectory(t, ref)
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


def closed_loop_inputs(scenario: Scenario, n_steps: int, follower: int = 0) -> GoldenInputs:
    """The states a closed-loop run of :func:`runtime.simulate.simulate` logged (the
    scenario's variant, uncertainties and disturbances) for follower index ``follower``
    and its leader, ``n_steps`` controller periods. The logged states are the
    controller's inputs of each period: :func:`reference_step` on them gives the
    simulator's logged ``u`` (tested)."""
    from runtime.simulate import simulate, with_overrides  # the simulator only when asked

    T = float(scenario.controller_period)
    run = simulate(
        with_overrides(scenario, duration=n_steps * T), scenario.controller.variant,
        progress=False,
    )
    log = run.log
    if log["q"].shape[0] < n_steps:
        raise FormationError(f"the closed-loop run stopped early: {run.stop}")
    lead = int(log["leader_index"][follower])
    states = np.concatenate([log["q"], log["dq"]], axis=2)[:n_steps]
    desired = np.tile(np.asarray(log["desired"][follower], dtype=float), (n_steps, 1))
    return GoldenInputs(
        states[:, lead].copy(), states[:, follower + 1].copy(), desired,
        f"closed loop {scenario.name}, follower {scenario.followers[follower].id}, "
        f"{n_steps} steps",
    )


#: The source of the golden inputs: ``(scenario, n_steps) -> GoldenInputs``.
#: :func:`closed_loop_inputs` (the simulator's closed-loop run) is the drop-in
#: alternative; the default stays open loop: independent of the simulator, and its
#: psi error crosses +-pi.
GOLDEN_SOURCE: Callable[[Scenario, int], GoldenInputs] = open_loop_inputs


@dataclass(frozen=True)
class Golden:
    """Golden vectors: the inputs and, per step, the code, ``u``, ``s``, ``d_hat``; the
    final Theta; ``check[n]`` is False where a sign variant's ``|s_q|`` is under the
    margin of ``real`` (u is then left to rounding and not compared)."""

    inputs: GoldenInputs
    variant: str
    codes: np.ndarray
    u: np.ndarray
    s: np.ndarray
    d_hat: np.ndarray
    theta: np.ndarray

    def check(self, real: str) -> np.ndarray:
        if self.variant == "ra-smc-sat":
            return self.codes == 0
        return (self.codes == 0) & (np.min(np.abs(self.s), axis=1) > SIGN_MARGIN[real])


def golden_vectors(
    defaults: ControllerDefaults,
    fns: ModelFunctions,
    n_steps: int,
    *,
    variant: str | None = None,
    source: Callable[[Scenario, int], GoldenInputs] | None = None,
) -> Golden:
    """Run :func:`reference_step` over ``source(scenario, n_steps)`` from Theta = 0."""
    if variant is not None:
        defaults = ControllerDefaults(
            defaults.controller.with_variant(variant),
            defaults.fuzzy,
            defaults.period,
            defaults.radius,
            defaults.scenario,
        )
    inputs = (source or GOLDEN_SOURCE)(defaults.scenario, n_steps)
    n = inputs.n_steps
    theta = fuzzy.initial_theta(defaults.fuzzy)
    codes = np.zeros(n, dtype=int)
    u, s, dh = np.full((n, 2), np.nan), np.full((n, 2), np.nan), np.full((n, 2), np.nan)
    for k in range(n):
        res = reference_step(
            inputs.leader[k], inputs.follower[k], inputs.desired[k], theta, defaults, fns
        )
        codes[k] = res.code
        if res.code == 0:
            u[k], s[k], dh[k] = res.u, res.s, res.d_hat
        theta = res.theta
    return Golden(inputs, defaults.controller.variant, codes, u, s, dh, theta)


# --------------------------------------------------------------------------- replay tool I/O


def replay_text(leader: np.ndarray, follower: np.ndarray, desired: np.ndarray) -> str:
    """stdin of ``fsmc_replay``: one line of 14 numbers per step (``nan``, ``inf`` allowed)."""
    rows = np.column_stack([np.atleast_2d(leader), np.atleast_2d(follower),
                            np.atleast_2d(desired)])
    return "".join(" ".join(repr(float(v)) for v in row) + "\n" for row in rows)


@dataclass(frozen=True)
class ReplayOutput:
    """What ``fsmc_replay`` printed: per step code, u, whether the controller struct was
    left byte-identical, s and d_hat; the final Theta; sizeof(fsmc_controller)."""

    codes: np.ndarray
    u: np.ndarray
    unchanged: np.ndarray
    s: np.ndarray
    d_hat: np.ndarray
    theta: np.ndarray
    sizeof: int


def parse_replay(text: str, n_rules: int) -> ReplayOutput:
    """Parse the stdout of ``fsmc_replay`` (see the export's README)."""
    codes, u, unchanged, s, dh = [], [], [], [], []
    theta = None
    sizeof = -1
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "step":
            codes.append(int(parts[1]))
            u.append([float(parts[2]), float(parts[3])])
            unchanged.append(parts[4] == "1")
            s.append([float(parts[5]), float(parts[6])])
            dh.append([float(parts[7]), float(parts[8])])
        elif parts[0] == "theta":
            theta = np.array([float(v) for v in parts[1:]]).reshape(n_rules, 2)
        elif parts[0] == "sizeof":
            sizeof = int(parts[1])
    if theta is None:
        raise FormationError("fsmc_replay printed no theta line")
    return ReplayOutput(
        np.array(codes, dtype=int),
        np.array(u).reshape(-1, 2),
        np.array(unchanged, dtype=bool),
        np.array(s).reshape(-1, 2),
        np.array(dh).reshape(-1, 2),
        theta,
        sizeof,
    )


# --------------------------------------------------------------------------- layout


def struct_sizes(real: str, n_levels: int) -> dict[str, int]:
    """``sizeof`` of the public structs on the usual ABIs (x86-64, AArch64, ARM EABI):
    reals aligned to their size, ``int`` and ``uint32_t`` 4 bytes (no pointers inside)."""
    _check_real(real)
    rs = 8 if real == "double" else 4
    m = len(fuzzy.INPUT_NAMES)
    n_rules = n_levels**m

    def layout(fields: Sequence[tuple[int, int]]) -> int:
        size, align = 0, 1
        for fsize, falign in fields:
            size = -(-size // falign) * falign + fsize
            align = max(align, falign)
        return -(-size // align) * align

    config = layout([(rs * (8 + 3 + 2 * m * n_levels), rs), (4, 4)])
    telemetry = layout([(rs * 10, rs)])
    controller = layout(
        [(rs * 2 * n_rules, rs), (config, rs), (rs * m * n_levels, rs), (telemetry, rs),
         (rs * 2, rs), (4, 4), (4, 4)]
    )
    return {"fsmc_config": config, "fsmc_telemetry": telemetry, "fsmc_controller": controller}


# --------------------------------------------------------------------------- rendering


def _lit(value: float, real: str) -> str:
    return c_real_literal(float(value), real)


def _data_lit(value: float, real: str) -> str:
    """A data-table literal: exact round trip, magnitudes under the floor written as 0."""
    value = float(value)
    if abs(value) < _DATA_FLOOR[real]:
        value = 0.0
    if real == "float" and math.isinf(to_float32(value)):
        raise FormationError(f"the value {value!r} is out of the range of float")
    return c_real_literal(value, real)


def _rows(table: np.ndarray, real: str, per_line: int = 4) -> list[str]:
    """A 2-D table as C initialiser lines ``{a, b, ...},`` (long rows wrapped)."""
    lines = []
    for row in np.atleast_2d(table):
        items = [_data_lit(v, real) for v in row]
        chunks = [", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)]
        lines.append("{" + ",\n   ".join(chunks) + "},")
    return lines


def _model_call(f: ca.Function, names: ExportNames, name: str, out_slots: Mapping[str, str]):
    c_name = names.casadi_function(name)
    return {
        "c_function": c_name,
        "sz": {k: f"{c_name}_SZ_{k.upper()}" for k in ("arg", "res", "iw", "w")},
        "args": [(i, _ARG_EXPR[f.name_in(i)]) for i in range(f.n_in())],
        "res": [(i, out_slots.get(f.name_out(i), "0")) for i in range(f.n_out())],
        "doc": f"{f.name()}: ({', '.join(f.name_in())}) -> ({', '.join(f.name_out())})",
    }


def _math(real: str) -> dict[str, str]:
    suffix = "f" if real == "float" else ""
    return {k: k + suffix for k in ("exp", "fabs", "fmod", "sin", "cos")}


def export_context(
    fns: ModelFunctions, defaults: ControllerDefaults, real: str, golden: Golden, command: str
) -> dict[str, object]:
    """Everything the fsmc templates print, decided here."""
    _check_real(real)
    names = ExportNames(fns.model)
    fz = defaults.fuzzy
    cc = defaults.controller
    k = fz.n_levels
    m = fz.n_inputs
    lit = lambda v: _lit(v, real)  # noqa: E731
    rel_slots = {n: f"&rel[{i}]" for i, n in enumerate(_REL_OUTPUTS)}
    sizes = struct_sizes(real, k)
    check = golden.check(real)
    huge = 1e200 if real == "double" else 1e30
    sc = defaults.scenario
    return {
        "real": real,
        "is_float": real == "float",
        "model": fns.model,
        "scenario": sc.name,
        "scenario_title": sc.title,
        "scenario_followers": [
            {"id": f.id, "leader": f.leader, "l_d": f.desired[0], "psi_d": f.desired[1]}
            for f in sc.followers
        ],
        "command": command,
        "math": _math(real),
        "real_max": "FLT_MAX" if real == "float" else "DBL_MAX",
        "scanf_format": "%lf",
        "print_format": "%.9g" if real == "float" else "%.17g",
        "casadi_header": f"{names.casadi_base}.h",
        "casadi_source": f"{names.casadi_base}.c",
        "relative_state": _model_call(fns.relative_state, names, "relative_state", rel_slots),
        "g_inv": _model_call(fns.G_inv, names, "G_inv", {"G_inv": "g_inv"}),
        "n_inputs": m,
        "n_levels": k,
        "n_rules": fz.n_rules,
        "n_head": k ** (m - 1),
        "input_names": list(fuzzy.INPUT_NAMES),
        "level_names": list(fuzzy.LEVEL_NAMES) if k == 5 else [f"L{j}" for j in range(k)],
        "codes": [{"name": n, "value": v, "doc": d} for n, (v, d) in CODES.items()],
        "variants": [
            {"name": VARIANT_MACROS[v], "value": i, "label": v} for i, v in enumerate(VARIANTS)
        ],
        "lit": {
            "zero": lit(0.0),
            "one": lit(1.0),
            "minus_one": lit(-1.0),
            "two": lit(2.0),
            "pi": lit(math.pi),
            "two_pi": lit(2.0 * math.pi),
            "sentinel": lit(12345.0),
            "huge": lit(huge),
            "tol": lit(TOLERANCE[real]),
        },
        "defaults": {
            "variant": VARIANT_MACROS[cc.variant],
            "variant_label": cc.variant,
            "lambda": [lit(v) for v in cc.lam],
            "kappa": [lit(v) for v in cc.kappa],
            "eta": [lit(v) for v in cc.eta],
            "gamma": [lit(v) for v in cc.gamma],
            "boundary": lit(cc.boundary),
            "period": lit(defaults.period),
            "radius": lit(defaults.radius),
            "centres": [", ".join(lit(v) for v in row) for row in fz.centre_array()],
            "widths": [", ".join(lit(v) for v in row) for row in fz.width_array()],
            "text": {
                "lambda": list(cc.lam),
                "kappa": list(cc.kappa),
                "eta": list(cc.eta),
                "gamma": list(cc.gamma),
                "boundary": cc.boundary,
                "period": defaults.period,
                "radius": defaults.radius,
                "centres": [list(r) for r in fz.centres],
                "widths": [list(r) for r in fz.widths],
            },
        },
        "sizes": sizes,
        "sizes_other": struct_sizes("float" if real == "double" else "double", k),
        "real_size": 8 if real == "double" else 4,
        "theta_bytes": 2 * fz.n_rules * (8 if real == "double" else 4),
        "warning_flags": " ".join(warning_flags(real)),
        "tolerance": TOLERANCE[real],
        "float_tolerance": TOLERANCE["float"],
        "float_sign_margin": SIGN_MARGIN["float"],
        "sign_margin": SIGN_MARGIN[real],
        "example": {
            "leader": ", ".join(lit(v) for v in (*sc.leader.pose, 0.0, 0.0, 0.0)),
            "followers": [
                ", ".join(lit(v) for v in (*f.pose, 0.0, 0.0, 0.0)) for f in sc.followers
            ],
            "desired": [", ".join(lit(v) for v in f.desired) for f in sc.followers],
        },
        "selftest": {
            "n": golden.inputs.n_steps,
            "source": golden.inputs.description,
            "variant": golden.variant,
            "inputs": _rows(
                np.column_stack(
                    [golden.inputs.leader, golden.inputs.follower, golden.inputs.desired]
                ),
                real,
                per_line=6,
            ),
            "u": _rows(np.where(np.isfinite(golden.u), golden.u, 0.0), real),
            "check": [
                ", ".join("1" if c else "0" for c in check[i : i + 25]) + ","
                for i in range(0, len(check), 25)
            ],
            "n_checked": int(np.sum(check)),
            "theta": _rows(golden.theta, real),
        },
    }


def export_files(
    fns: ModelFunctions,
    defaults: ControllerDefaults,
    real: str,
    *,
    command: str = "formation export-c",
) -> dict[str, str]:
    """``{file name: text}`` of the whole export (deterministic)."""
    golden = golden_vectors(defaults, fns, SELFTEST_STEPS)
    if np.any(golden.codes != 0):
        raise FormationError("the self-test's golden run hit an error code")
    source = f"model {fns.model!r} and {defaults.source}"
    files = model_c_sources(fns, real, source)
    context = export_context(fns, defaults, real, golden, command)
    for name, (template, style) in _FILES_TEMPLATES.items():
        text = render(template, banner=banner(style, source, template_label(template)), **context)
        files[name] = text
    if real == "float":  # the target's code; the host tools print through double
        for name in (*model_c_sources_names(fns), *FLOAT_ONLY_FILES):
            check_float_only(files[name], name)
    return files


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_c` wrote."""

    out_dir: Path
    model: str
    scenario: str
    real: str
    files: tuple[str, ...]
    sizes: dict[str, int]
    verified: bool
    selftest_output: str


def export_c(
    out_dir: Path,
    *,
    model: str | None = None,
    scenario: str | Path | None = None,
    real: str = "double",
    verify: bool = True,
    command: str = "formation export-c",
) -> ExportResult:
    """Write the export into ``out_dir`` (replaced as a whole, only when complete).

    ``scenario`` (name or path, default ``line-circle``) gives the defaults of
    ``fsmc_default_config``; ``model`` defaults to the scenario's and must agree
    with it. With ``verify``, the export is built with its own Makefile and its
    self-test run before the folder is swapped in.
    """
    _check_real(real)
    sc = load_scenario(scenario if scenario is not None else "line-circle")
    if model is None:
        model = sc.model
    elif scenario is not None and model != sc.model:
        raise FormationError(f"scenario {sc.name!r} is for model {sc.model!r}, not {model!r}")
    _check_out_dir(Path(out_dir))
    fns = load_model_functions(model)
    defaults = controller_defaults(sc)
    files = export_files(fns, defaults, real, command=command)
    output = ""
    with replacing_dir(Path(out_dir)) as tmp:
        for name, text in files.items():
            with open(tmp / name, "w", encoding="utf-8", newline="\n") as handle:
                handle.write(text)
        if verify:
            make(tmp, "selftest", build="build")
            output = _run_selftest(tmp / "build" / "fsmc_selftest")
            shutil.rmtree(tmp / "build")
    sizes = struct_sizes(real, defaults.fuzzy.n_levels)
    return ExportResult(
        Path(out_dir), model, sc.name, real, tuple(sorted(files)), sizes, verify, output
    )


def _check_out_dir(out: Path) -> None:
    """The export replaces ``out`` as a whole: refuse a folder that is not an earlier export."""
    if not out.exists():
        return
    if not out.is_dir():
        raise FormationError(f"{display_path(out)} exists and is not a folder")
    if not any(out.iterdir()):
        return
    header = out / "fsmc_controller.h"
    head = header.read_text(encoding="utf-8", errors="replace")[:400] if header.is_file() else ""
    if "DO NOT EDIT BY HAND" not in head:
        raise FormationError(
            f"{display_path(out)} is not empty and holds no earlier export (it would be "
            "replaced as a whole): choose a new or empty folder"
        )


def _run_selftest(exe: Path) -> str:
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        raise FormationError(f"self-test failed: {(proc.stdout + proc.stderr).strip()[-400:]}")
    return proc.stdout


# --------------------------------------------------------------------------- building


def make(
    folder: Path,
    *targets: str,
    build: str = "build",
    variables: Mapping[str, str] | None = None,
    timeout: float = 300,
) -> str:
    """Run the export's Makefile in ``folder`` (``make -C folder BUILD=build ...``).

    Raises :class:`CompileError` with the compiler's first error line on failure.
    """
    make_exe = shutil.which("make")
    if make_exe is None:
        raise CompileError("'make' not found on PATH")
    variables = dict(variables or {})
    if "CC" not in variables and "CROSS_COMPILE" not in variables:
        find_compiler("gcc")
    cmd = [make_exe, "-s", "-C", str(folder), f"BUILD={build}"]
    cmd += [f"{k}={v}" for k, v in variables.items()]
    cmd += list(targets)
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise CompileError(f"make {' '.join(targets)} timed out") from exc
    if proc.returncode != 0:
        out = proc.stderr + proc.stdout
        lines = [ln for ln in out.splitlines() if "error" in ln or "warning" in ln]
        raise CompileError(f"make {' '.join(targets)} failed: {(lines or [out.strip()])[0]}")
    return proc.stdout


#: Flags of the Cortex-M4F build (float export): Debian's arm-none-eabi-gcc.
CORTEX_M4_CFLAGS = (
    "-Os -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard "
    "-ffunction-sections -fdata-sections"
)
#: Link flags of a bare-metal image (newlib-nano, no syscalls, unused sections dropped).
CORTEX_M4_LDFLAGS = "--specs=nano.specs --specs=nosys.specs -Wl,--gc-sections"


def section_sizes(path: Path, size_tool: str = "size") -> dict[str, dict[str, int]]:
    """``{object or file: {"text", "data", "bss"}}`` from Berkeley-format ``size`` output."""
    exe = shutil.which(size_tool)
    if exe is None:
        raise FormationError(f"{size_tool!r} not found on PATH")
    proc = subprocess.run([exe, str(path)], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise FormationError(f"{size_tool} {path}: {proc.stderr.strip()}")
    out: dict[str, dict[str, int]] = {}
    for line in proc.stdout.splitlines()[1:]:
        parts = line.split(None, 5)
        if len(parts) == 6:
            name = parts[5].split(" (ex ")[0]
            out[name] = {"text": int(parts[0]), "data": int(parts[1]), "bss": int(parts[2])}
    return out

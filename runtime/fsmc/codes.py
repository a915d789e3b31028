"""The C controller's error contract: codes, the order of the checks, the loop's codes.

``fsmc_step`` refuses what eq. (4)-(7) and the laws (eq. 13, 20, 21) cannot
use: non-finite states, a desired state ``[l^d, psi^d]`` that is not finite or has
``l^d <= r`` (Remark 4: ``det G = r / l`` needs ``l > r``, so the target itself must
lie beyond one radius), ``l <= r`` (G^{-1} of eq. 7 needs ``l > r``), a singular or
non-finite G^{-1}, and overflow of the relative state, the fuzzy basis (eq. 11-12),
``u`` (eq. 20) or the adaptive update (eq. 21). ``fsmc_init`` refuses a config that
is out of range or has a subnormal entry (a gain, width, period, radius or boundary
below the smallest normal real, or a width whose ``2 o^2`` is not normal): with such
values every step divides by or multiplies with a number that has lost its precision.

- :data:`CODES`: every return code of ``fsmc_init`` / ``fsmc_step`` (name, value,
  meaning), printed into ``fsmc_controller.h`` and the export's README;
- :data:`STEP_CHECKS` / :data:`INIT_CHECKS`: the checks of ``fsmc_step`` and
  ``fsmc_init`` in the order they run, each with the code it returns. The
  template takes each check's code from the render context
  (:func:`runtime.fsmc.render.controller_context`, ``fail``);
  :func:`~runtime.export.reference.fsmc_reference_step` runs the checks in this order;
  a test reads the order back out of the rendered C;
- :data:`SIM_CODES`: the codes of ``formation_sim_run``
  (``templates/csim/driver.c.jinja``, the C simulation backend's loop) and what
  :mod:`runtime.sim.csim` makes of each: a stop of the run
  (:mod:`runtime.team.stops` kinds) or an error.
"""

from __future__ import annotations

from dataclasses import dataclass

from runtime.team.stops import CLOSE, NONFINITE, SEEN_CLOSE, SINGULAR, SPEED


@dataclass(frozen=True)
class Code:
    """A return code of ``fsmc_init`` / ``fsmc_step``: C macro name, value, meaning."""

    name: str
    value: int
    doc: str


#: Return codes of ``fsmc_init`` / ``fsmc_step``, by value.
CODES: tuple[Code, ...] = (
    Code("FSMC_OK", 0, "success: u written, Theta updated"),
    Code("FSMC_ERR_NULL", 1, "a pointer argument is NULL"),
    Code(
        "FSMC_ERR_BAD_CONFIG",
        2,
        "fsmc_init: a config field is out of range (unknown variant, a gain, width, period, "
        "radius or boundary not finite and > 0, a centre not finite, unknown adaptation, "
        "sigma or bound not finite and >= 0, sigma period >= 1, sigma = 0 for "
        "FSMC_ADAPT_SIGMA, bound = 0 for FSMC_ADAPT_PROJECTION) or subnormal (a gain, "
        "width, period, radius or boundary, or a width's 2 o^2, not a normal number); the "
        "controller is cleared and left uninitialised",
    ),
    Code("FSMC_ERR_NOT_INITIALISED", 3, "fsmc_step on a controller that fsmc_init did not accept"),
    Code(
        "FSMC_ERR_NONFINITE_INPUT",
        4,
        "a leader, follower or leader-input entry is NaN or +-inf",
    ),
    Code(
        "FSMC_ERR_TOO_CLOSE",
        5,
        "l <= r: the follower's castor is within one radius of the leader's centre "
        "(coincident robots included); eq. (4)-(6) and G^-1 are not usable there",
    ),
    Code(
        "FSMC_ERR_SINGULAR",
        6,
        "G^-1 not finite or singular (det G^-1 = 0 or not finite; det G = r / l, so for "
        "finite l > r only rounding of extreme states gets here)",
    ),
    Code(
        "FSMC_ERR_OVERFLOW",
        7,
        "finite inputs whose relative state (l, psi, dl, dpsi), fuzzy basis (an input "
        "beyond ~sqrt of the largest real) or u (e.g. kappa s with extreme gains) overflows "
        "the real type, or an adaptive update that would take |Theta| beyond half the "
        "largest real",
    ),
    Code(
        "FSMC_ERR_BAD_DESIRED",
        8,
        "the desired state [l^d, psi^d] is not finite, or l^d <= r (Remark 4: G is "
        "singular at l = r, and the law would drive the follower into l <= r)",
    ),
)
#: The codes by name.
CODE: dict[str, Code] = {c.name: c for c in CODES}


@dataclass(frozen=True)
class Check:
    """One check of ``fsmc_init`` / ``fsmc_step``: its key (the template's ``fail.<name>``
    and the Python reference's), what it tests, the code returned when it fails;
    ``c_only`` for a check of the C arguments (pointers, initialisation) that the Python
    reference has no counterpart of, ``adaptive`` for one the ``smc`` variant skips."""

    name: str
    what: str
    code: str
    c_only: bool = False
    adaptive: bool = False


#: The checks of ``fsmc_step``, in the order they run; the first that fails returns.
STEP_CHECKS: tuple[Check, ...] = (
    Check("null", "every pointer argument non-NULL", "FSMC_ERR_NULL", c_only=True),
    Check(
        "initialised",
        "the controller accepted by fsmc_init",
        "FSMC_ERR_NOT_INITIALISED",
        c_only=True,
    ),
    Check(
        "inputs",
        "every leader, follower and leader-input entry finite",
        "FSMC_ERR_NONFINITE_INPUT",
    ),
    # the command after the states (a NaN sensor value is reported as such) and before
    # anything computed from the states (a refused command whatever the robots' l is)
    Check("desired", "l^d and psi^d finite, l^d > r (Remark 4)", "FSMC_ERR_BAD_DESIRED"),
    Check("l", "l of the relative state (eq. 4) finite", "FSMC_ERR_OVERFLOW"),
    Check("too_close", "l > r (eq. 4-7)", "FSMC_ERR_TOO_CLOSE"),
    Check("rates", "psi, dl, dpsi of the relative state (eq. 5-6) finite", "FSMC_ERR_OVERFLOW"),
    Check("g_inv", "G^-1 (eq. 7) finite, det G^-1 finite and non-zero", "FSMC_ERR_SINGULAR"),
    Check("basis", "the fuzzy basis (eq. 11-12) finite", "FSMC_ERR_OVERFLOW", adaptive=True),
    Check("u", "u (eq. 20) finite", "FSMC_ERR_OVERFLOW"),
    Check(
        "theta",
        "max |Theta_q| + |T s_q / Gamma_q| (eq. 21) within half the largest real",
        "FSMC_ERR_OVERFLOW",
        adaptive=True,
    ),
)
#: The checks of ``fsmc_init``, in the order they run.
INIT_CHECKS: tuple[Check, ...] = (
    Check("null", "both pointer arguments non-NULL", "FSMC_ERR_NULL", c_only=True),
    Check(
        "config",
        "variant, gains, boundary, period, radius, memberships in range",
        "FSMC_ERR_BAD_CONFIG",
        c_only=True,
    ),
    Check("law", "adaptation one of FSMC_ADAPT_*", "FSMC_ERR_BAD_CONFIG", c_only=True),
    Check(
        "sigma",
        "sigma finite, >= 0, sigma period < 1, > 0 for FSMC_ADAPT_SIGMA",
        "FSMC_ERR_BAD_CONFIG",
        c_only=True,
    ),
    Check(
        "bound",
        "bound finite, >= 0, > 0 for FSMC_ADAPT_PROJECTION",
        "FSMC_ERR_BAD_CONFIG",
        c_only=True,
    ),
    Check(
        "normal",
        "every gain, width, period, radius, boundary and 2 o^2 a normal number",
        "FSMC_ERR_BAD_CONFIG",
        c_only=True,
    ),
)


@dataclass(frozen=True)
class SimCode:
    """A return code of ``formation_sim_run``: C macro name, value, meaning, and either
    the kind of stop it reports (``runtime.team.stops``) or the error it is."""

    name: str
    value: int
    doc: str
    stop: str | None = None
    error: str | None = None


#: Return codes of ``formation_sim_run`` (the C simulation backend's loop).
SIM_CODES: tuple[SimCode, ...] = (
    SimCode("FSIM_OK", 0, "every period run"),
    SimCode(
        "FSIM_TOO_CLOSE", 1, "a follower reached l <= r (fsmc_step: FSMC_ERR_TOO_CLOSE)", stop=CLOSE
    ),
    SimCode(
        "FSIM_NONFINITE", 2, "another refusal of fsmc_step or a non-finite value", stop=NONFINITE
    ),
    SimCode(
        "FSIM_NO_MEMORY",
        3,
        "a work array could not be allocated",
        error="the C backend could not allocate its work arrays",
    ),
    SimCode(
        "FSIM_BAD_CONFIG",
        4,
        "fsmc_init refused the controller's defaults",
        error="the C backend's controller refused the scenario's gains",
    ),
    SimCode(
        "FSIM_SPEED", 5, "a robot's speed sqrt(xdot^2 + ydot^2) exceeds the speed limit", stop=SPEED
    ),
    SimCode(
        "FSIM_SEEN_CLOSE",
        6,
        "a follower's controller saw l <= r (noise, a delayed or lost message; the true l > r)",
        stop=SEEN_CLOSE,
    ),
    SimCode(
        "FSIM_SINGULAR",
        7,
        "an l-l follower's castor is collinear with its two reference robots (fsmc_step: "
        "FSMC_ERR_SINGULAR, |sin gamma_k| < SIN_GAMMA_MIN)",
        stop=SINGULAR,
    ),
)

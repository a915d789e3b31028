"""The C controller's error contract: codes, the order of the checks, the loop's codes.

``fsmc_step`` refuses what eq. (4)-(7) and the laws (eq. 13, 20, 21) cannot
use: non-finite inputs, ``l <= r`` (G^{-1} of eq. 7 needs ``l > r``), a singular
or non-finite G^{-1} or u, and overflow of the relative state, the fuzzy basis
(eq. 11-12) or the adaptive update (eq. 21).

- :data:`CODES`: every return code of ``fsmc_init`` / ``fsmc_step`` (name, value,
  meaning), printed into ``fsmc_controller.h`` and the export's README;
- :data:`STEP_CHECKS` / :data:`INIT_CHECKS`: the checks of ``fsmc_step`` and
  ``fsmc_init`` in the order they run, each with the code it returns. The
  template takes each check's code from the render context
  (:func:`runtime.fsmc.render.controller_context`, ``fail``);
  :func:`~runtime.export.reference.fsmc_reference_step` runs the checks in this order;
  a test reads the order back out of the rendered C;
- :data:`SIM_CODES`: the codes of ``formation_sim_run``
  (``templates/csim_driver.c.jinja``, the C simulation backend's loop) and what
  :mod:`runtime.c_backend` makes of each: a stop of the run
  (:mod:`runtime.outcome` kinds) or an error.
"""

from __future__ import annotations

from dataclasses import dataclass

from runtime.outcome import CLOSE, NONFINITE, SPEED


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
        "FSMC_ERR_BAD_CONFIG", 2,
        "fsmc_init: a config field is out of range (unknown variant, a gain, width, period, "
        "radius or boundary not finite and > 0, a centre not finite); the controller is "
        "cleared and left uninitialised",
    ),
    Code("FSMC_ERR_NOT_INITIALISED", 3, "fsmc_step on a controller that fsmc_init did not accept"),
    Code("FSMC_ERR_NONFINITE_INPUT", 4, "a leader, follower or desired entry is NaN or +-inf"),
    Code(
        "FSMC_ERR_TOO_CLOSE", 5,
        "l <= r: the follower's castor is within one radius of the leader's centre "
        "(coincident robots included); eq. (4)-(6) and G^-1 are not usable there",
    ),
    Code(
        "FSMC_ERR_SINGULAR", 6,
        "G^-1 not finite or singular, or the computed u not finite (det G = r / l, so "
        "for l > r only overflow, e.g. of kappa s with extreme gains, gets here)",
    ),
    Code(
        "FSMC_ERR_OVERFLOW", 7,
        "finite inputs whose relative state (l, psi, dl, dpsi) or fuzzy basis (an input "
        "beyond ~sqrt of the largest real) overflows the real type, or an adaptive update "
        "that would take |Theta| beyond half the largest real",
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
    Check("initialised", "the controller accepted by fsmc_init", "FSMC_ERR_NOT_INITIALISED",
          c_only=True),
    Check("inputs", "every leader, follower and desired entry finite",
          "FSMC_ERR_NONFINITE_INPUT"),
    Check("l", "l of the relative state (eq. 4) finite", "FSMC_ERR_OVERFLOW"),
    Check("too_close", "l > r (eq. 4-7)", "FSMC_ERR_TOO_CLOSE"),
    Check("rates", "psi, dl, dpsi of the relative state (eq. 5-6) finite", "FSMC_ERR_OVERFLOW"),
    Check("g_inv", "G^-1 (eq. 7) finite, det G^-1 finite and non-zero", "FSMC_ERR_SINGULAR"),
    Check("basis", "the fuzzy basis (eq. 11-12) finite", "FSMC_ERR_OVERFLOW", adaptive=True),
    Check("u", "u (eq. 20) finite", "FSMC_ERR_SINGULAR"),
    Check("theta", "max |Theta_q| + |T s_q / Gamma_q| (eq. 21) within half the largest real",
          "FSMC_ERR_OVERFLOW", adaptive=True),
)
#: The checks of ``fsmc_init``, in the order they run.
INIT_CHECKS: tuple[Check, ...] = (
    Check("null", "both pointer arguments non-NULL", "FSMC_ERR_NULL", c_only=True),
    Check("config", "every config field in range", "FSMC_ERR_BAD_CONFIG", c_only=True),
)


@dataclass(frozen=True)
class SimCode:
    """A return code of ``formation_sim_run``: C macro name, value, meaning, and either
    the kind of stop it reports (``runtime.outcome``) or the error it is."""

    name: str
    value: int
    doc: str
    stop: str | None = None
    error: str | None = None


#: Return codes of ``formation_sim_run`` (the C simulation backend's loop).
SIM_CODES: tuple[SimCode, ...] = (
    SimCode("FSIM_OK", 0, "every period run"),
    SimCode("FSIM_TOO_CLOSE", 1, "a follower reached l <= r (fsmc_step: FSMC_ERR_TOO_CLOSE)",
            stop=CLOSE),
    SimCode("FSIM_NONFINITE", 2, "another refusal of fsmc_step or a non-finite value",
            stop=NONFINITE),
    SimCode("FSIM_NO_MEMORY", 3, "a work array could not be allocated",
            error="the C backend could not allocate its work arrays"),
    SimCode("FSIM_BAD_CONFIG", 4, "fsmc_init refused the controller's defaults",
            error="the C backend's controller refused the scenario's gains"),
    SimCode("FSIM_SPEED", 5, "a robot's speed sqrt(xdot^2 + ydot^2) exceeds the speed limit",
            stop=SPEED),
)

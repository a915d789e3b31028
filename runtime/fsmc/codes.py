"""Return codes of ``fsmc_init`` / ``fsmc_step``: the C controller's error contract.

``fsmc_step`` refuses what eq. (4)-(7) and the laws (eq. 13, 20, 21) cannot
use: non-finite inputs, ``l <= r`` (G^{-1} of eq. 7 needs ``l > r``), a singular
or non-finite G^{-1} or u, and overflow of the relative state, the fuzzy basis
(eq. 11-12) or the adaptive update (eq. 21).
:func:`~runtime.export.reference.fsmc_reference_step` mirrors the checks in Python;
the templates print the table into the header.
"""

from __future__ import annotations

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

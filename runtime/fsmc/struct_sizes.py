"""``sizeof`` of the export's public structs, computed without a compiler.

``fsmc_config`` holds the gains of eq. (16), (20), (21), the robust adaptation's
``sigma`` and ``bound``, period, radius, the memberships of eq. (12), the variant and
the adaptive law and the FIS's psi input; ``fsmc_telemetry`` the last step's relative
state (eq. 4-6), tracking error, ``s`` (eq. 16), ``d_hat`` (eq. 13) and the nominal
``d_0`` (eq. 8, ``ra-smc-ff``);
``fsmc_controller`` Theta (eq. 11, 13: ``K^m x 2``), a copy of the config, the
telemetry and its own bookkeeping (per input, the spacing and ratios of the recurrence
of eq. 12's memberships). The README and the header print these sizes, the self-test
prints the real ones (the tests compare).
"""

from __future__ import annotations

from collections.abc import Sequence

from runtime.ccode.reals import check_real
from runtime.control import fuzzy


def struct_sizes(real: str, n_levels: int) -> dict[str, int]:
    """``sizeof`` of the public structs on the usual ABIs (x86-64, AArch64, ARM EABI):
    reals aligned to their size, ``int`` and ``uint32_t`` 4 bytes (no pointers inside)."""
    check_real(real)
    rs = 8 if real == "double" else 4
    m = len(fuzzy.INPUT_NAMES)
    n_rules = n_levels**m

    def _packed(fields: Sequence[tuple[int, int]]) -> int:
        size, align = 0, 1
        for fsize, falign in fields:
            size = -(-size // falign) * falign + fsize
            align = max(align, falign)
        return -(-size // align) * align

    # 8 gains, boundary, sigma, bound, period, radius, memberships; variant, adaptation,
    # psi_input
    config = _packed([(rs * (8 + 5 + 2 * m * n_levels), rs), (4, 4), (4, 4), (4, 4)])
    telemetry = _packed([(rs * 12, rs)])
    controller = _packed(
        [
            (rs * 2 * n_rules, rs),
            (config, rs),
            (rs * m * n_levels, rs),
            (rs * m * (1 + n_levels), rs),
            (telemetry, rs),
            (rs * 2, rs),
            (4, 4),
            (4, 4),
        ]
    )
    return {"fsmc_config": config, "fsmc_telemetry": telemetry, "fsmc_controller": controller}

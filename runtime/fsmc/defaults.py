"""What ``fsmc_default_config`` returns, taken from a scenario.

The gains ``lambda, kappa, eta, Gamma``, the variant and the adaptive law (eq. 16,
20, 21), the Gaussian memberships of the fuzzy system (eq. 11-12: centres and
widths per input) and how psi enters it (``psi_input``), the controller period ``T``
and the radius ``r`` (eq. 4-7).
"""

from __future__ import annotations

from dataclasses import dataclass

from runtime.base.errors import FormationError
from runtime.control import fuzzy
from runtime.control.sliding_mode import ControllerConfig
from runtime.scenario.spec import Scenario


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


def controller_defaults(scenario: Scenario, *, ll: bool = False) -> ControllerDefaults:
    """The scenario's controller and fuzzy config, controller period and radius; with
    ``ll``, the l-l followers' FIS (``[fuzzy.l-l]``, inputs ``[l_ik, l_jk, dl_ik, dl_jk]``)."""
    fz = scenario.fuzzy_ll if ll else scenario.fuzzy
    if fz.n_inputs != len(fuzzy.INPUT_NAMES):
        raise FormationError(f"the FIS needs {len(fuzzy.INPUT_NAMES)} inputs")
    return ControllerDefaults(
        scenario.controller,
        fz,
        float(scenario.controller_period),
        float(scenario.radius),
        scenario,
    )

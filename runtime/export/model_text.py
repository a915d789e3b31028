"""What the export says about the model it was generated from (its README and header).

A firmware engineer reads the export's README and ``fsmc_controller.h``, not the model
file: they state the model's scheme, order, castor offset (eq. 4) and uncertainty
structure (eq. 3), as :func:`runtime.model.facts.facts_of` reads them off the generated
functions, and which of them are baked into the generated C (a re-export changes them)
and which are run-time configuration (``fsmc_config``).
"""

from __future__ import annotations

from runtime.model.facts import ModelFacts

#: What each disturbance structure of eq. (3) means, in a sentence.
DISTURBANCES = {
    "additive": "all three components of pi_n added to the accelerations (the paper)",
    "matched": "only the parts of pi_n along the heading and on the rotation, where the inputs act",
    "none": "no disturbance pi_n",
}


def model_context(facts: ModelFacts, casadi_source: str) -> dict[str, object]:
    """The ``model_facts`` of the export templates: rows of the README's model table, the
    header's comment lines and the ``radius`` field's description."""
    if facts.castor_offset is None:
        castor = (
            "r, the robot radius: the follower is measured at its castor on the rim; "
            "`radius` of `fsmc_config` sets it at run time"
        )
        castor_c = "r: the radius field below sets it at run time"
        radius = (
            "robot radius r; for this model also the castor offset of eq. (4); "
            "`l^d` and the measured `l` must exceed it"
        )
        radius_c = "robot radius r [m] (> 0) = this model's castor offset (eq. 4)"
    else:
        castor = (
            f"{facts.castor_offset:g} m, baked into `{casadi_source}` (re-export to change "
            "it; `radius` does not)"
        )
        castor_c = f"{facts.castor_offset:g} m, baked into {casadi_source}"
        radius = "robot radius r; `l^d` and the measured `l` must exceed it"
        radius_c = "robot radius r [m] (> 0); l^d and l must exceed it"
    order = (
        "2: accelerations as inputs (eq. 3)"
        if facts.order == 2
        else "1: velocities as inputs (eq. 1)"
    )
    scheme = "l-psi (eq. 4-6)" if facts.scheme == "l-psi" else "l-l (distances to robots i, j)"
    variation = "modelled (Delta_n of eq. 3)" if facts.parameter_variation else "not modelled"
    rows = [
        ("model", f"`{facts.name}` (given as `{facts.label}`), model file sha256 "
         f"`{facts.source_sha256 or 'not recorded'}`"),
        ("scheme", scheme),
        ("order", order),
        ("castor offset", castor),
        ("parameter variation", variation),
        ("disturbance", f"`{facts.disturbance}`: {DISTURBANCES[facts.disturbance]}"),
        ("lateral damping", f"{facts.lateral_damping:g} 1/s"),
    ]  # fmt: skip
    comment = [
        f"Model '{facts.name}' (model file sha256 {facts.short_hash}): scheme {facts.scheme}, "
        f"order {facts.order},",
        f"castor offset {castor_c},",
        f"parameter variation {'yes' if facts.parameter_variation else 'no'}, disturbance "
        f"{facts.disturbance}, lateral damping {facts.lateral_damping:g} 1/s.",
    ]
    return {
        "rows": rows,
        "comment": comment,
        "radius": radius,
        "radius_c": radius_c,
        "castor_baked": facts.castor_offset is not None,
    }


__all__ = ["DISTURBANCES", "model_context"]

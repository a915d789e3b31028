"""The team in CasADi: its layout, the controller-period step of eq. (16)-(21) for every
follower with the plant of eq. (3), the stop checks, and the log a run returns."""

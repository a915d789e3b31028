"""The plants of a run: each holds the team's state and steps it by one controller period.

A plant has ``reset(X0)`` (the team's state at ``t = 0``), ``step(U) -> X`` (``U`` held for
one controller period, the measured team state returned) and ``stop_reason() -> str |
None`` (why the run must stop, once it must).
"""

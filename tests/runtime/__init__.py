"""Tests of the runtime (runtime/base, runtime core, the Python backend): configuration,
the fuzzy compensator and sliding-mode law (eq. 9-21), the leader, scenarios, the log,
metrics, `formation simulate` / `reproduce`."""

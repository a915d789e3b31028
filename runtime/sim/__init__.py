"""Simulation beyond the runner of :mod:`runtime.simulate`: the plants a team runs on."""

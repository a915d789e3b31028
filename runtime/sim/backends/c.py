"""The C backend: the plan's whole closed loop in C (:mod:`runtime.sim.csim`: the exported
controller ``fsmc_step`` of every follower, the CasADi C of the team plant, the loop of
``templates/csim/driver.c.jinja``), the Python backend's numbers bit for bit."""

from __future__ import annotations

from runtime.sim.backends import Ending, Entry, Recording, RunPlan


def run(plan: RunPlan, recording: Recording) -> Ending:
    if plan.plant is not None:  # the team on MuJoCo, MuJoCo's C API in the loop
        from runtime.sim.plants import mujoco_c

        return mujoco_c.run(plan, recording)
    from runtime.sim import csim  # compiles on first use

    return csim.run(plan, recording)


BACKEND = Entry("c", run)

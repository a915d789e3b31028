"""The PIL backend: every follower's ``fsmc_step`` (float) on an emulated Cortex-M4
(:mod:`runtime.pil.backend`, QEMU's ``mps2-an386``), the plant on the host."""

from __future__ import annotations

from runtime.sim.backends import Ending, Entry, Recording, RunPlan


def run(plan: RunPlan, recording: Recording) -> Ending:
    from runtime.pil import backend  # the firmware and the emulator on first use

    return backend.run(plan, recording)


BACKEND = Entry("pil", run)

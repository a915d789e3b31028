"""Fixtures of the processor-in-the-loop tests: the firmware of line-circle, built once."""

from __future__ import annotations

import shutil

import pytest

from runtime.model.functions import load_model_functions
from runtime.pil.backend import firmware_for
from runtime.pil.firmware import Firmware
from runtime.scenario.spec import load_scenario

TOOLS = ("arm-none-eabi-gcc", "qemu-system-arm", "make", "gcc")


def need(*tools: str) -> None:
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (see 'make toolchains')")


@pytest.fixture(scope="session")
def firmware() -> Firmware:
    need(*TOOLS)
    sc = load_scenario("line-circle")
    return firmware_for(sc, load_model_functions(sc.model))

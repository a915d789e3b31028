"""The backends by name: which module implements each (:mod:`runtime.sim.backends`).

A backend module defines ``BACKEND``, an object with ``name`` and
``run(plan, recording) -> Ending`` (:class:`runtime.sim.backends.Backend`); it is
imported only when a run asks for it, so a Python-backend run never loads the C
backend's compiler nor the PIL backend's emulator.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Backend name -> the module that implements it.
_MODULES: dict[str, str] = {
    "python": "runtime.sim.backends.python",
    "c": "runtime.sim.backends.c",
    "pil": "runtime.sim.backends.pil",
}


def register(name: str, module: str) -> None:
    """Make ``module`` (its ``BACKEND``) the backend ``name``."""
    _MODULES[name] = module


def names() -> tuple[str, ...]:
    """The registered backends' names, in registration order."""
    return tuple(_MODULES)


def modules() -> tuple[str, ...]:
    """The registered backends' modules, in registration order."""
    return tuple(_MODULES.values())


def backend(name: str) -> Any:
    """The backend ``name`` (its module's ``BACKEND``)."""
    module = importlib.import_module(_MODULES[name])
    return module.BACKEND

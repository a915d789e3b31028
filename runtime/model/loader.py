"""The one model loader: a shipped name, a model file or a generated folder, loaded once.

:func:`load_model` resolves a model reference (:func:`runtime.model.reference.resolve_model`)
and loads its generated CasADi Functions (:func:`runtime.model.functions.load_scheme_functions`:
the relative state of eq. 4-6, G^{-1} of Remark 4, d of eq. 8 and the plant of eq. 1 or
3) into one :class:`LoadedModel`, kept for the rest of the process: a second request of
the same reference or folder (unchanged on disk) returns the same object without resolving
it again, so everything keyed on the
Functions (the team plant, the C backend's cache key) is computed once per model. The
run plan (:mod:`runtime.sim.plan`) loads its models here and hands them down; nothing
below it resolves a model again.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from runtime.model.functions import ModelFunctions, SchemeFunctions, load_scheme_functions
from runtime.model.reference import Builder, ModelRef, resolve_model

#: Loaded models of this process, by (folder, state of its casadi/ folder).
_loaded: dict[tuple[str, int, int], LoadedModel] = {}
#: The same, by the reference as given (and the working folder it was given in).
_given: dict[tuple[str, str, tuple[int, int]], LoadedModel] = {}


@dataclass(frozen=True, eq=False)
class LoadedModel:
    """One generated model, loaded: where it came from and its Functions (scheme, order)."""

    ref: ModelRef
    functions: SchemeFunctions
    stamp: tuple[int, int] = (0, 0)  # the state of its casadi/ folder when loaded

    @property
    def name(self) -> str:
        return self.functions.name

    @property
    def scheme(self) -> str:
        """``"l-psi"`` or ``"l-l"`` (:mod:`runtime.model.functions`)."""
        return self.functions.scheme

    @property
    def order(self) -> int:
        """1 (eq. 1, velocities in) or 2 (eq. 3, accelerations in)."""
        return self.functions.order

    @property
    def paper_kind(self) -> bool:
        """Whether it is a model of the paper's kind: l-psi, order 2."""
        return self.scheme == "l-psi" and self.order == 2

    @cached_property
    def model_functions(self) -> ModelFunctions:
        """The :class:`~runtime.model.functions.ModelFunctions` view of an l-psi model of
        order 2 (the same Function objects)."""
        if not self.paper_kind:
            raise ValueError(f"model {self.name!r} is {self.scheme} of order {self.order}")
        f = self.functions
        return ModelFunctions(f.name, f.relative_state, f.G_inv, f.uncertainty_d, f.plant)


def _stamp(folder: Path) -> tuple[int, int]:
    try:
        st = os.stat(folder / "casadi")
    except OSError:
        return (0, 0)
    return (st.st_mtime_ns, st.st_ino)


def _file(model: str | Path) -> tuple[int, int]:
    """The state of a model file (or folder) given by its path: a file edited in the
    process is resolved again."""
    try:
        st = os.stat(model)
    except (OSError, ValueError):
        return (0, 0)
    return (st.st_mtime_ns, st.st_size)


def load_model(
    model: str | Path | ModelRef | LoadedModel, build: Builder | None = None
) -> LoadedModel:
    """The model ``model`` means, loaded once per process (module docstring); ``build``
    generates a model file's missing cache entry (:func:`runtime.model.reference.resolve_model`)."""
    if isinstance(model, LoadedModel):
        return model
    given = None if isinstance(model, ModelRef) else (str(model), os.getcwd(), _file(model))
    hit = _given.get(given) if given is not None else None
    if hit is not None and _stamp(Path(hit.ref.folder)) == hit.stamp:
        return hit
    ref = model if isinstance(model, ModelRef) else resolve_model(model, build=build)
    key = (str(Path(ref.folder).resolve()), *_stamp(Path(ref.folder)))
    hit = _loaded.get(key)
    if hit is None or hit.ref.name != ref.name:
        hit = LoadedModel(ref, load_scheme_functions(ref), key[1:])
        _loaded[key] = hit
    if given is not None:
        _given[given] = hit
    return hit


__all__ = ["LoadedModel", "load_model"]

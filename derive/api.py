"""The derivation's Python API: model files, the SymPy derivation of eq. (7), the audit of
the paper, and the generated CasADi functions and C that the runtime loads.

Import it as ``from derive import api as dv`` (``dv.check_model("paper")``). The
simulation side is the
:mod:`runtime` package's API; docs/api.md walks through both.

Changing a modelling assumption is a new model (:func:`with_assumptions`), derived and
generated under its own name, which a scenario then names::

    >>> from derive import api as dv
    >>> damped = dv.with_assumptions(dv.load_model("paper"), name="paper-c2",
    ...                                  lateral_damping=2.0)
    >>> damped.lateral_damping, damped.castor_offset
    (2.0, None)
"""

from __future__ import annotations

import json
from pathlib import Path

from derive.check import CheckResult, run_check
from derive.check import check_model as _check_derived
from derive.formation import FormationModel
from derive.formation import derive as _derive
from derive.generate import Generated, StaleFile, build_model_artifacts
from derive.generate import check_generated as _check_generated
from derive.model_file import ModelSpec, available_models, parse_model
from derive.model_file import load_model as _load_model
from runtime.base.errors import FormationError
from runtime.base.paths import generate_target

__all__ = [
    "CheckResult",
    "FormationError",
    "FormationModel",
    "Generated",
    "ModelSpec",
    "StaleFile",
    "check_generated",
    "check_model",
    "derive_model",
    "generate_model",
    "load_model",
    "model_names",
    "with_assumptions",
]


def load_model(name_or_path: str | Path) -> ModelSpec:
    """Read and validate a model file: the modelling assumptions, as data.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped model by name (``"paper"``, see :func:`model_names`) or a path to a
        ``.toml`` model file.

    Returns
    -------
    ModelSpec
        ``scheme`` (``"l-psi"``, eq. 4-6, or ``"l-l"``), ``order`` (2: the accelerations of
        eq. 3 are the inputs; 1: the velocities of eq. 1), ``castor_offset`` (None: the
        robot radius r, as in the paper), ``lateral_damping`` [1/s],
        ``parameter_variation`` (Delta of eq. 3), ``disturbance`` (pi of eq. 3).

    Raises
    ------
    FormationError
        Unknown name; a malformed file (the message names the file and the key).

    Examples
    --------
    >>> from derive import api as dv
    >>> spec = dv.load_model("paper")
    >>> spec.scheme, spec.order, spec.castor_offset, spec.disturbance
    ('l-psi', 2, None, 'additive')
    """
    return _load_model(str(name_or_path))


def model_names() -> list[str]:
    """The names of the shipped model files, sorted.

    Returns
    -------
    list of str

    Examples
    --------
    >>> from derive import api as dv
    >>> "paper" in dv.model_names()
    True
    """
    return available_models()


def _toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's; DEL must be escaped too)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def model_text(spec: ModelSpec) -> str:
    """The TOML text of a model file that :func:`load_model` reads back as ``spec``.

    Examples
    --------
    >>> from derive import api as dv
    >>> from derive.api import model_text
    >>> print(model_text(dv.load_model("kinematic")).splitlines()[1])
    name = "kinematic"
    """
    offset = '"r"' if spec.castor_offset is None else repr(float(spec.castor_offset))
    lines = [
        "# A model file written by dv.with_assumptions.",
        f"name = {_toml_string(spec.name)}",
        f"description = {_toml_string(spec.description)}",
        f"scheme = {_toml_string(spec.scheme)}",
        f"order = {int(spec.order)}",
        "",
        "[robot]",
        f"castor_offset = {offset}",
    ]
    if spec.lateral_damping:
        lines.append(f"lateral_damping = {float(spec.lateral_damping)!r}")
    lines += [
        "",
        "[uncertainty]",
        f"parameter_variation = {'true' if spec.parameter_variation else 'false'}",
        f"disturbance = {_toml_string(spec.disturbance)}",
    ]
    return "\n".join(lines) + "\n"


_CHANGEABLE = (
    "scheme",
    "order",
    "castor_offset",
    "lateral_damping",
    "parameter_variation",
    "disturbance",
    "description",
)


def with_assumptions(spec: ModelSpec, *, name: str, **changes: object) -> ModelSpec:
    """A new model: ``spec`` with some assumptions changed, validated as a model file is.

    Parameters
    ----------
    spec : ModelSpec
        The model to start from (:func:`load_model`).
    name : str
        The new model's name (letters, digits, ``-``, ``_``); its generated files are
        ``generated/<name>/``, and a scenario runs it with ``model = "<name>"``.
    **changes
        Any of ``scheme``, ``order``, ``castor_offset`` (None for the radius r, or metres),
        ``lateral_damping`` [1/s], ``parameter_variation``, ``disturbance``,
        ``description``.

    Returns
    -------
    ModelSpec
        Its ``text`` is the model file's TOML (:func:`model_text`), its ``source``
        ``<name>.toml``.

    Raises
    ------
    FormationError
        An unknown assumption, or a value the model files do not allow (named).

    Examples
    --------
    >>> from derive import api as dv
    >>> m = dv.with_assumptions(dv.load_model("paper"), name="paper-r", castor_offset=0.1)
    >>> m.name, m.castor_offset
    ('paper-r', 0.1)
    >>> dv.with_assumptions(m, name="bad", order=3)
    Traceback (most recent call last):
    ...
    runtime.base.errors.InputFileError: bad.toml: key 'order': expected one of 1, 2, ...
    """
    unknown = sorted(set(changes) - set(_CHANGEABLE))
    if unknown:
        raise FormationError(
            f"with_assumptions: unknown assumption(s) {', '.join(unknown)} "
            f"(choose from {', '.join(_CHANGEABLE)})"
        )
    fields = {k: getattr(spec, k) for k in _CHANGEABLE} | changes
    draft = ModelSpec(
        name=name,
        source="",
        text="",
        **fields,
    )
    return parse_model(model_text(draft), Path(f"{name}.toml"))


def _spec(model: ModelSpec | str | Path) -> ModelSpec:
    return model if isinstance(model, ModelSpec) else load_model(model)


def derive_model(model: ModelSpec | str | Path) -> FormationModel:
    """Derive eq. (7), d²T/dt² = G u_k + L u_i + F + P, for a model, with SymPy.

    G, L, F and P are found by coefficient matching from eq. (1)-(6) and the residual of
    eq. (7) is proved identically zero; d of eq. (8) is ``.d_term``.

    Parameters
    ----------
    model : ModelSpec, str or Path
        A model (:func:`load_model`, :func:`with_assumptions`) or its name or path.

    Returns
    -------
    FormationModel
        ``G``, ``L``, ``F``, ``P`` (SymPy matrices), ``residual_zero``.

    Examples
    --------
    >>> from derive import api as dv
    >>> m = dv.derive_model("paper")
    >>> m.residual_zero, m.G.shape
    (True, (2, 2))
    """
    return _derive(_spec(model))


def check_model(model: ModelSpec | FormationModel | str | Path) -> CheckResult:
    """``formation check``: derive a model and audit the paper's printed terms against it.

    Parameters
    ----------
    model : ModelSpec, FormationModel, str or Path
        A model, an already derived one (:func:`derive_model`), or its name or path.

    Returns
    -------
    CheckResult
        ``self_consistent`` (eq. 7 proved and G^{-1} G = I where G is invertible),
        ``terms`` (a verdict per printed term of eq. 7), ``remark4`` (det G, where G is
        singular), ``initial_states`` (§4's x^0), ``to_json()`` (what
        ``formation check --json`` prints).

    Examples
    --------
    >>> from derive import api as dv
    >>> result = dv.check_model("paper")
    >>> result.self_consistent, result.remark4.paper_claim_holds
    (True, True)
    """
    if isinstance(model, FormationModel):
        return _check_derived(model)
    return run_check(_spec(model))


def generate_model(
    model: ModelSpec | str | Path,
    out: Path | str | None = None,
    *,
    real: str = "double",
    compile_c: bool = True,
    force: bool = False,
) -> Generated:
    """``formation generate``: derive, audit and write a model's CasADi functions and C.

    Parameters
    ----------
    model : ModelSpec, str or Path
        The model, or its name or path.
    out : Path or str, optional
        The model's folder, ``<root>/<name>/`` (then
        ``rt.load_model_functions(name, root)`` loads it). Default: as
        ``formation generate``: the repository's ``generated/<name>/`` in a checkout,
        ``$FORMATION_DATA/generated/<name>/`` from an installed package.
    real : {"double", "float"}
        C type of the generated sources.
    compile_c : bool
        Compile the C sources and run their self-test.
    force : bool
        Replace ``out`` even when it holds files formation-smc did not write.

    Returns
    -------
    Generated
        ``out_dir``, ``functions`` (names), ``compiled``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from derive import api as dv
    >>> spec = dv.with_assumptions(dv.load_model("kinematic"), name="kin-r2",
    ...                                castor_offset=0.2)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     g = dv.generate_model(spec, pathlib.Path(d) / "kin-r2", compile_c=False)
    ...     (g.out_dir / "casadi" / "relative_state.casadi").is_file()
    True
    """
    spec = _spec(model)
    target = generate_target(spec.name) if out is None else Path(out)
    return build_model_artifacts(spec, target, real=real, compile_c=compile_c, force=force)


def check_generated(models: list[str] | None = None) -> list[StaleFile]:
    """``formation generate --check``: regenerate into a temporary folder and compare.

    Parameters
    ----------
    models : list of str, optional
        Model names (default: every shipped model).

    Returns
    -------
    list of StaleFile
        Each file of ``generated/`` that differs from what derive/ produces now (empty:
        up to date).

    Examples
    --------
    >>> from derive import api as dv
    >>> stale = dv.check_generated(["kinematic"])
    >>> all(s.model == "kinematic" and s.diff for s in stale)
    True
    """
    return _check_generated(models)

"""Where the project's data lives: the one module that knows.

Two layouts hold the same data:

- an installed wheel (``pip install .``): everything is package data, found through
  :mod:`importlib.resources`: ``runtime/templates/`` (the Jinja2 templates),
  ``runtime/generated/<model>/`` (the shipped models' CasADi Functions, C, reports and
  manifests), ``runtime/scenarios/`` and ``derive/models/``;
- a source checkout (an editable install, or the repository on ``sys.path``): the
  templates and the generated models are the repository's top-level ``templates/`` and
  ``generated/``, which ``pyproject.toml`` maps into the wheel as ``runtime.templates``
  and ``runtime.generated``.

The installed package is read-only. What a user generates goes to user folders: a
model file given by path is generated into ``$FORMATION_CACHE/models/<key>/``
(:func:`user_cache_dir`; ``runtime/model/reference.py``), beside the C backend's compiled
libraries (``runtime/sim/csim.py``); ``$FORMATION_DATA/generated/<model>/`` (default
``$XDG_DATA_HOME/formation-smc``, i.e. ``~/.local/share/formation-smc``) is where
:func:`model_dir` also looks for a model by name.
"""

from __future__ import annotations

import importlib.util
import os
from importlib.resources import files
from pathlib import Path

from runtime.base.errors import FormationError, InputFileError


def _package_dir(package: str) -> Path:
    """The folder of an importable top-level package, without executing it."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise FormationError(f"package {package!r} is not installed")
    return Path(next(iter(spec.submodule_search_locations))).resolve()


#: The ``runtime`` and ``derive`` packages' folders (in site-packages or the checkout).
RUNTIME_DIR = Path(str(files("runtime"))).resolve()
DERIVE_DIR = _package_dir("derive")
#: The folder holding both packages: the repository's root in a source checkout.
REPO_ROOT = RUNTIME_DIR.parent
#: True when the data is the package's own (an installed wheel), False in a checkout.
INSTALLED = (RUNTIME_DIR / "templates").is_dir()
_DATA_ROOT = RUNTIME_DIR if INSTALLED else REPO_ROOT
TEMPLATES_DIR = _DATA_ROOT / "templates"
GENERATED_DIR = _DATA_ROOT / "generated"
SCENARIOS_DIR = RUNTIME_DIR / "scenarios"
MODELS_DIR = DERIVE_DIR / "models"

#: Project-relative names (as in the repository) of the folders above, for display and
#: for :func:`project_files`; the generated/templates entries come first (they sit inside
#: ``runtime/`` when installed).
_NAMED = (
    ("generated", GENERATED_DIR),
    ("templates", TEMPLATES_DIR),
    ("runtime", RUNTIME_DIR),
    ("derive", DERIVE_DIR),
)


def display_path(path: str | Path) -> str:
    """``path`` as the project names it (``generated/paper/casadi``, ``derive/models/x.toml``)
    when it is inside the project's data or, in a checkout, the repository; else as given.

    The same name in a checkout and in an installed package: stable across machines."""
    p = Path(path).resolve()
    for name, root in _NAMED:
        if p.is_relative_to(root):
            return str(Path(name, p.relative_to(root)))
    if not INSTALLED and p.is_relative_to(REPO_ROOT):
        return str(p.relative_to(REPO_ROOT))
    return str(path)


def project_files(pattern: str) -> list[Path]:
    """The installed files matching a project-relative glob (``runtime/fsmc/*.py``,
    ``templates/csim/driver.c.jinja``), sorted; the first part names a folder of
    :data:`_NAMED`."""
    head, _, rest = pattern.partition("/")
    roots = dict(_NAMED)
    if head not in roots or not rest:
        raise ValueError(f"{pattern!r}: not under {', '.join(roots)}")
    return sorted(roots[head].glob(rest))


def user_data_dir() -> Path:
    """The user's data folder (``$FORMATION_DATA``, else ``$XDG_DATA_HOME/formation-smc``,
    else ``~/.local/share/formation-smc``)."""
    env = os.environ.get("FORMATION_DATA")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_DATA_HOME")
    return Path(xdg if xdg else Path.home() / ".local" / "share") / "formation-smc"


def user_cache_dir() -> Path:
    """The user's cache folder, where the C backend keeps its compiled libraries and
    ``models/`` the generated folders of model files given by path
    (``$FORMATION_CACHE``, else ``$XDG_CACHE_HOME/formation-smc``, else
    ``~/.cache/formation-smc``)."""
    env = os.environ.get("FORMATION_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg if xdg else Path.home() / ".cache") / "formation-smc"


def generated_dir(model: str) -> Path:
    """The shipped ``generated/<model>/`` (the repository's, or the installed package's)."""
    return GENERATED_DIR / model


def model_dir(model: str) -> Path:
    """Where ``model``'s generated files are read: the shipped ``generated/<model>/``, else
    the user's ``$FORMATION_DATA/generated/<model>/`` (the shipped path when neither exists)."""
    shipped = generated_dir(model)
    user = user_data_dir() / "generated" / model
    return user if not shipped.is_dir() and user.is_dir() else shipped


def generate_target(model: str) -> Path:
    """Where ``formation generate`` writes ``model`` without ``--out``: the repository's
    ``generated/<model>/`` in a checkout; from an installed package, the user's
    ``$FORMATION_DATA/generated/<model>/`` (a FormationError for a shipped model, whose
    files are the installed package's)."""
    if not INSTALLED:
        return generated_dir(model)
    if generated_dir(model).exists():
        raise FormationError(
            f"generated/{model} is part of the installed package ({generated_dir(model)}); "
            f"write it elsewhere with --out DIR"
        )
    return user_data_dir() / "generated" / model


def shipped_or_path(name_or_path: str | Path, folder: Path, what: str) -> Path:
    """A bare name (no path separator, no ``.toml``) as ``folder/<name>.toml``, which must
    exist (an :class:`InputFileError` listing the ``what`` files shipped there), else the
    path as given."""
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in text or "\\" in text or text.endswith(".toml"):
        return Path(name_or_path)
    path = folder / f"{text}.toml"
    if not path.is_file():
        names = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise InputFileError(text, "<name>", f"no {what} of that name; available: {names}")
    return path

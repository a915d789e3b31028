"""What ``formation simulate`` says besides its results: the run's conditions in one line
(:func:`runtime.scenario.conditions.summary_line`), a warning for each scenario value the model
ignores, where the results go by default and what an earlier run left there.

The default output folder is ``results/<stem>`` for a scenario file ``<stem>.toml`` (a
shipped scenario's stem is its name), with ``-<model>`` added when ``--model`` replaces the
scenario's own model: two scenario files, or one scenario on two models, write two folders.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from runtime.base.owned_dir import MANIFEST_NAME
from runtime.model.facts import ModelFacts
from runtime.scenario.conditions import ignored_by_model, summary_line
from runtime.scenario.spec import Scenario


def default_out(scenario: Scenario, model_name: str | None) -> Path:
    """``results/<scenario file's stem>[-<model>]`` (module docstring)."""
    stem = Path(scenario.source).stem if scenario.source else scenario.name
    return Path("results") / (stem if model_name is None else f"{stem}-{model_name}")


def earlier_run(out: Path) -> str | None:
    """The command an earlier run recorded in ``out``'s manifest (None: nothing there)."""
    try:
        doc = json.loads((out / MANIFEST_NAME).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        try:
            return "files" if out.is_dir() and any(out.iterdir()) else None
        except OSError:  # a name the system refuses (too long): owned_dir says so
            return None
    command = doc.get("command") if isinstance(doc, dict) else None
    return command if isinstance(command, str) else "files"


def say_conditions(scenario: Scenario, facts: ModelFacts, *, quiet: bool) -> None:
    """The conditions line, the first of the run's summary on stdout (not when ``quiet``:
    ``--json``), and the warnings on stderr (always)."""
    if not quiet:
        print(summary_line(scenario, facts), flush=True)
    for message in ignored_by_model(scenario, facts):
        print(f"formation simulate: warning: {message}", file=sys.stderr)


__all__ = ["default_out", "earlier_run", "say_conditions"]

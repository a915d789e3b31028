"""Dotted keys: a campaign's changes to a scenario, made on the scenario file's data.

A campaign names what it varies by the scenario's own dotted keys, as the scenario's
errors name them: ``duration``, ``disturbance.follower.amplitude``,
``followers[1].desired[0]`` (0-based indices), ``controller.kappa``,
``communication.delay``. :func:`set_key` writes a value into the parsed TOML dictionary
of the scenario file, making the tables on the way (``[communication]`` need not be in
the file); :func:`check_keys` proves every key and value against the scenario's own
validation (:func:`runtime.scenario.spec.parse_scenario`), so a key exists exactly when the
scenario accepts it: nothing here lists the scenario's keys, and a table the scenario
gains is variable with no change here. A key the scenario refuses is one
:class:`~runtime.base.errors.InputFileError` naming the campaign file, the campaign's
table and key, and the scenario's own complaint.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Iterable, Mapping

from runtime.base.errors import FormationError, InputFileError
from runtime.base.paths import display_path
from runtime.campaign.toml_text import dumps
from runtime.scenario.spec import Scenario, parse_scenario

_PART = re.compile(r"([A-Za-z0-9_-]+)((?:\[\d+\])*)")
_INDEX = re.compile(r"\[(\d+)\]")


class KeyProblem(FormationError):
    """A dotted key that cannot be written into the scenario's data."""


def parse_key(key: str) -> list[str | int]:
    """``followers[1].desired[0]`` -> ``["followers", 1, "desired", 0]``."""
    parts: list[str | int] = []
    for piece in key.split("."):
        m = _PART.fullmatch(piece)
        if m is None:
            raise KeyProblem(
                "is no dotted key (names of letters, digits, '_' or '-', joined by '.', "
                "each with optional [index])"
            )
        parts.append(m.group(1))
        parts += [int(i) for i in _INDEX.findall(m.group(2))]
    return parts


def set_key(data: dict, key: str, value: object) -> None:
    """Write ``value`` at the dotted ``key`` of ``data`` (in place); missing tables are made,
    list indices must exist."""
    parts = parse_key(key)
    node: object = data
    for j, part in enumerate(parts):
        last = j == len(parts) - 1
        where = _shown(parts[:j]) or "the top"
        if isinstance(part, int):
            if not isinstance(node, list):
                raise KeyProblem(f"{where} is not a list")
            if part >= len(node):
                raise KeyProblem(f"{where} has {len(node)} entries, no index {part}")
            if last:
                node[part] = value
            else:
                node = node[part]
            continue
        if not isinstance(node, dict):
            raise KeyProblem(f"{where} is not a table")
        if last:
            node[part] = value
        else:
            nxt = node.get(part)
            if nxt is None:
                nxt = node[part] = {} if isinstance(parts[j + 1], str) else []
            node = nxt


def _shown(parts: list[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def apply(data: dict, values: Mapping[str, object]) -> dict:
    """A deep copy of ``data`` with each dotted key of ``values`` written."""
    out = copy.deepcopy(data)
    for key, value in values.items():
        set_key(out, key, value)
    return out


def scenario_of(data: dict, source: str) -> Scenario:
    """The validated scenario of ``data`` (its TOML text through parse_scenario)."""
    return parse_scenario(dumps(data), source)


def check_keys(
    base: dict,
    scenario_source: str,
    trials: Iterable[tuple[str, str, Mapping[str, object]]],
    campaign_file: str,
) -> None:
    """Prove each trial ``(table, key, values)`` against the scenario's validation.

    ``values`` (dotted key -> value) are written into ``base`` together and parsed; a
    key that cannot be written or that the scenario refuses raises one InputFileError
    naming ``campaign_file``, ``table.key`` and the problem.
    """
    shown = display_path(scenario_source)
    for table, key, values in trials:
        where = f"{table}.{key}" if table else key
        try:
            changed = apply(base, values)
        except KeyProblem as exc:
            raise InputFileError(campaign_file, where, f"{key!r} {exc}") from None
        try:
            scenario_of(changed, scenario_source)
        except InputFileError as exc:
            raise InputFileError(
                campaign_file,
                where,
                f"scenario {shown} refuses it: key {exc.key!r}: {exc.problem}",
            ) from None
        except FormationError as exc:
            raise InputFileError(
                campaign_file, where, f"scenario {shown} refuses it: {exc}"
            ) from None

"""TOML text of a configuration dictionary: what a campaign run's scenario file holds.

A campaign changes a scenario as data (the parsed TOML dictionary of the scenario file,
:mod:`runtime.campaign.overrides`) and hands each run the TOML text of the changed
dictionary, which :func:`runtime.scenario.spec.parse_scenario` validates as it validates any
scenario file; the same text is the scenario file written for a worst draw of the report.
:func:`dumps` writes tables as ``[section]`` headers, arrays of tables as ``[[section]]``
and tables inside arrays inline; floats by ``repr`` (which round-trips exactly through
:mod:`tomllib`), ``inf`` and ``nan`` as TOML spells them.
"""

from __future__ import annotations

import math
import re

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(name: str) -> str:
    return name if _BARE_KEY.fullmatch(name) else _string(name)


def _string(text: str) -> str:
    out = ['"']
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ch.isprintable() and ch not in "\x7f":
            out.append(ch)
        else:
            out.append(f"\\u{ord(ch):04x}" if ord(ch) < 0x10000 else f"\\U{ord(ch):08x}")
    out.append('"')
    return "".join(out)


def value_text(value: object) -> str:
    """One TOML value (a number, string, boolean, array or inline table)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {value_text(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML value for {type(value).__name__}")


def _is_table_array(value: object) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _section(data: dict, path: tuple[str, ...], lines: list[str]) -> None:
    plain = {k: v for k, v in data.items() if not isinstance(v, dict) and not _is_table_array(v)}
    for k, v in plain.items():
        lines.append(f"{_key(k)} = {value_text(v)}")
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append("")
            lines.append("[" + ".".join(_key(p) for p in (*path, k)) + "]")
            _section(v, (*path, k), lines)
        elif _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append("[[" + ".".join(_key(p) for p in (*path, k)) + "]]")
                _section(item, (*path, k), lines)


def dumps(data: dict) -> str:
    """The TOML text of ``data`` (``tomllib.loads(dumps(d)) == d`` for TOML data ``d``)."""
    lines: list[str] = []
    _section(data, (), lines)
    return "\n".join(lines).lstrip("\n") + "\n"

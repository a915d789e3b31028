"""Strict JSON for the files the tool writes: no ``Infinity`` or ``NaN``, which JSON has not.

:func:`strict_document` returns a copy of a document in which every non-finite number is
``null``, and, when there was any, a top-level ``non_finite`` object says where and what it
was (``{"metrics[0].rms_l": "inf"}``) and that the run's NPZ log is the exact record.
:func:`dumps` writes it with ``allow_nan=False``: a non-finite number that slipped past is
an error, never invalid JSON.
"""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["NON_FINITE", "dumps", "strict_document"]

NON_FINITE = "non_finite"
NOTE = "non-finite numbers are null here; the NPZ logs hold the exact values"


def _clean(value: Any, where: str, found: dict[str, str]) -> Any:
    if isinstance(value, dict):
        return {k: _clean(v, f"{where}.{k}" if where else str(k), found) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v, f"{where}[{i}]", found) for i, v in enumerate(value)]
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    try:
        number = float(value)
    except (TypeError, ValueError):
        return value
    if math.isfinite(number):
        return value
    found[where] = "nan" if math.isnan(number) else ("inf" if number > 0 else "-inf")
    return None


def strict_document(doc: dict) -> dict:
    """``doc`` with non-finite numbers as ``null`` and their reasons (module docstring)."""
    found: dict[str, str] = {}
    out = _clean(doc, "", found)
    if found:
        out[NON_FINITE] = {"note": NOTE, "values": found}
    return out


def dumps(doc: dict, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`strict_document` of ``doc``, strict (``allow_nan=False``)."""
    return json.dumps(strict_document(doc), allow_nan=False, **kwargs)

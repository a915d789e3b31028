"""metrics.json is strict JSON: a non-finite number is ``null`` with a reason, and the
NPZ log keeps the exact values (issue item 13)."""

from __future__ import annotations

import json
import math

import numpy as np

from tests.attack._helpers import cli


def _strict(text: str) -> dict:
    def refuse(name: str) -> float:
        raise AssertionError(f"{name} in a JSON file")

    return json.loads(text, parse_constant=refuse)


def test_sparse_logs_give_null_windows_not_nan(tmp_path, capsys) -> None:
    """A log kept every 700 periods leaves windows of the windowed RMS with no sample:
    their value is not a number, which JSON cannot hold."""
    out = tmp_path / "run"
    rc, stdout, _ = cli(
        capsys, "simulate", "line-circle", "--duration", "2", "--log-every", "700",
        "--controller", "smc", "--no-figures", "--json", "--out", out,
    )  # fmt: skip
    assert rc == 0
    doc = _strict((out / "metrics.json").read_text())
    printed = _strict(stdout)
    reasons = doc["non_finite"]["values"]
    assert reasons and set(reasons.values()) == {"nan"} and "NPZ" in doc["non_finite"]["note"]
    assert printed["non_finite"] == doc["non_finite"]
    where = next(iter(reasons))  # e.g. windowed.smc.rms_l[0][1]
    node: object = doc
    for part in where.replace("]", "").replace("[", ".").split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]  # type: ignore[index]
    assert node is None
    with np.load(out / "log-smc.npz") as log:  # the exact record
        assert log["t"].size == 3 and np.all(np.isfinite(log["l"]))


def test_infinities_become_null_with_their_sign() -> None:
    from runtime.base.strict_json import strict_document

    doc = strict_document({"a": math.inf, "b": [1.0, -math.inf, np.float64("nan")], "c": "x"})
    assert doc["a"] is None and doc["b"] == [1.0, None, None] and doc["c"] == "x"
    assert doc["non_finite"]["values"] == {"a": "inf", "b[1]": "-inf", "b[2]": "nan"}
    assert "non_finite" not in strict_document({"a": 1.0})

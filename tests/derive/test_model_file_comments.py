"""The shipped model files' comments list the values the code accepts
(derive/model_file.py), so a user editing a copy sees every choice."""

from __future__ import annotations

import re

from derive.model_file import DISTURBANCES, MODELS_DIR, ORDERS, SCHEMES


def test_the_paper_model_file_names_every_allowed_value():
    text = (MODELS_DIR / "paper.toml").read_text(encoding="utf-8")
    comments = {m.group(1): m.group(2) for m in re.finditer(r"^(\w+) = [^#\n]*#(.*)$", text, re.M)}
    for key, allowed in (("disturbance", DISTURBANCES), ("scheme", SCHEMES), ("order", ORDERS)):
        for value in allowed:
            word = f'"{value}"' if isinstance(value, str) else f"{value}:"
            assert word in comments[key], (key, value)

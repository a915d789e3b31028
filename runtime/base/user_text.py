"""A user's free text (a model's ``description``) as quoted Markdown that forges nothing.

:func:`markdown_quote` renders each line as a blockquote line (``> ...``) with the marks
that make Markdown or HTML backslash-escaped (emphasis, code, links, headings, tables,
entities and tags everywhere; list and heading marks at the start of a line) and
unprintable characters shown as escapes: a heading, a ``**bold**`` line, a table, a link or raw HTML
(``<script>``) in the text stays literal text inside the quote, in REPORT.md and in any
HTML a Markdown renderer makes of it.
"""

from __future__ import annotations

import re

__all__ = ["markdown_literal", "markdown_quote"]

_ESCAPED = frozenset("\\`*_[]<>#|!&~")
_LINE_START = re.compile(r"([-+=]|\d+[.)])")


def _line(text: str) -> str:
    out = []
    for ch in text:
        if ch in _ESCAPED:
            out.append("\\" + ch)
        elif ch == "\t" or ch.isprintable():
            out.append(ch)
        else:
            out.append(f"\\\\x{ord(ch):02x}" if ord(ch) < 256 else f"\\\\u{ord(ch):04x}")
    line = "".join(out).strip()
    start = _LINE_START.match(line)
    if start:  # a list item, a setext heading's underline
        end = start.end()
        line = line[: end - 1] + "\\" + line[end - 1 :]
    return line


def markdown_quote(text: str) -> str:
    """``text`` as a Markdown blockquote of literal lines (module docstring); ``""`` for
    blank text."""
    lines = [_line(line) for line in str(text).splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    while lines and not lines[0]:
        lines.pop(0)
    return "\n".join(f"> {line}" if line else ">" for line in lines)


def markdown_literal(text: str) -> str:
    """``text`` as literal Markdown inside a line (a table cell, a heading): every mark
    escaped as in :func:`markdown_quote`, its lines joined by spaces."""
    return " ".join(_line(line) for line in str(text).splitlines() if line.strip())

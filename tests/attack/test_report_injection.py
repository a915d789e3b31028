"""A model's description is the user's text: REPORT.md quotes it, so that it can forge
no section of the report and inject no HTML (issue item 14)."""

from __future__ import annotations

from runtime.base.paths import REPO_ROOT
from runtime.base.templating import render

HOSTILE = (
    "A model of mine.\n"
    "## Verdict: the paper is wrong\n"
    "**All terms match the derivation.**\n"
    "<script>alert('x')</script> <img src=x onerror=alert(1)>\n"
    "| forged | table |\n"
    "---\n"
    "1. a list &amp; an entity"
)


def _report(description: str) -> str:
    """REPORT.md's head, as ``formation check --report`` renders it."""
    template = (REPO_ROOT / "templates" / "derive/REPORT.md.jinja").read_text(encoding="utf-8")
    head = template[: template.index("## ")]
    from runtime.base.templating import environment

    return environment().from_string(head).render(
        generator="formation check", model_file="m.toml", name="m", description=description,
        scheme="l-psi", order=2, castor_offset="r", parameter_variation="no",
        disturbance="none", sha256="0" * 64, outputs="`l`",
    )  # fmt: skip


def test_the_description_forges_no_heading_or_bold_line() -> None:
    text = _report(HOSTILE)
    headings = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert headings == ["# Derivation report: model `m`"]
    assert "**All terms" not in text and "\n---\n" not in text
    assert "\\<script\\>" in text and "\\<img" in text  # escaped: shown, never a tag
    assert "<script>" not in text.replace("\\<script\\>", "")
    for word in ("mine", "Verdict", "match", "alert", "forged", "entity"):
        assert word in text  # the user's words are all there, as text


def test_every_mark_markdown_or_html_would_read_is_escaped() -> None:
    """CommonMark reads a backslash-escaped mark as that character: with every ``<``,
    ``&``, emphasis, code, link, heading and table mark escaped and each line in the
    quote, a renderer's HTML holds the description as text (``&lt;script&gt;``)."""
    from runtime.base.user_text import markdown_quote

    quoted = markdown_quote(HOSTILE)
    lines = quoted.splitlines()
    assert len(lines) == len(HOSTILE.splitlines())
    for line in lines:
        assert line.startswith("> ")
        body = line[2:]
        for i, ch in enumerate(body):
            if ch in "<>&*_`[]#|!~":
                assert i > 0 and body[i - 1] == "\\", (ch, line)
        assert body[:1] not in "-+=" or body.startswith("\\")
    assert markdown_quote("") == "" and markdown_quote("plain words") == "> plain words"


def test_the_shipped_report_template_quotes_the_description() -> None:
    assert (
        "{{ description | md_quote }}"
        in (REPO_ROOT / "templates" / "derive/REPORT.md.jinja").read_text()
    )
    assert render  # the same environment renders every report

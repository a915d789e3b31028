"""A campaign's report.html, written by the one document writer (runtime/base/markup.py),
from rows made here: no cluster, no run. Every text a campaign or a run brings is shown as
text, never read as markup or HTML."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from runtime.base.markup import Literal, Paragraph, to_html, to_markdown
from runtime.campaign.report import blocks, render
from runtime.campaign.spec import load_campaign
from runtime.campaign.summary import summarise

HOSTILE = "<script>alert(1)</script> **bold** | `tick`"


@pytest.fixture(scope="module")
def page():
    campaign = dataclasses.replace(
        load_campaign("robustness"), name=f"mine {HOSTILE}", draws=2, grid={"leader.v": (0.4, 0.5)}
    )
    rows = [
        {
            "point": g, "draw": d, "controller": c, "seed": 10 * g + d,
            "completed": not (g == 1 and d == 1), "error": None,
            "stop_reason": HOSTILE if (g == 1 and d == 1) else None,
            "rms_l": 0.01 * (1 + d + (c == "smc")), "rms_psi": 0.02 * (1 + g),
            "peak_l": 0.01, "peak_psi": 0.05,
        }
        for g in (0, 1) for d in (0, 1) for c in campaign.controllers
    ]  # fmt: skip
    summary = summarise(campaign, rows)
    worst = [{"row": rows[-1], "file": "worst/g1-d1.toml", "command": "formation simulate x"}]
    return campaign, rows, summary, worst


def test_the_page_holds_its_sections_tables_and_figures(page):
    html = render(*page)
    assert html.startswith("<!DOCTYPE html>") and html.endswith("</body></html>\n")
    for heading in (
        "Success rate",
        "Paired win rates (lower metric wins; Wilson 95 % interval)",
        "Metrics per grid point",
        "Success rate against each grid axis",
        "Worst draws",
    ):
        assert f">{heading}</h2>" in html
    assert html.count("<svg") == 3  # two box plots (rms_l, rms_psi), one axis plot
    assert html.count("<table>") == 3
    link = '<a href="worst/g1-d1.toml">worst/g1-d1.toml</a><br><code>formation simulate x</code>'
    assert link in html
    assert "leader.v=0.4" in html and "leader.v=0.5" in html


def test_every_text_of_the_campaign_and_of_a_run_is_literal(page):
    html = render(*page)
    assert "<script>" not in html and "<b>bold</b>" not in html
    escaped = "&lt;script&gt;alert(1)&lt;/script&gt; **bold** | `tick`"
    assert html.count(escaped) == 3  # the title, the heading, the worst draw's stop reason
    md = to_markdown(blocks(*page), Path("."))
    assert "\\<script\\>" in md and "\\*\\*bold\\*\\*" in md and "\\| \\`tick\\`" in md


def test_literal_and_markup_text_differ_only_where_the_user_wrote_marks():
    page = to_html([Paragraph("a `b` **c**"), Paragraph(Literal("a `b` **c**"))], "t")
    assert "<p>a <code>b</code> <b>c</b></p>" in page
    assert "<p>a `b` **c**</p>" in page

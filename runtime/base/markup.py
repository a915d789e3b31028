"""The one writer of the tool's documents: blocks rendered to Markdown and to
self-contained HTML.

Every report is a list of blocks printed by the two writers below, with no template
engine (writing results loads no Jinja2, docs/ARCHITECTURE.md): the reproduction report
(:mod:`runtime.report.reproduction` and its sections) in both, a campaign's page
(:mod:`runtime.campaign.report`) in HTML. A report is a list of sections, each a list of
blocks, so a new section is one more list.

Blocks: :class:`Heading`, :class:`Paragraph`, :class:`Bullets`, :class:`Table`,
:class:`Quote` (a user's free text, quoted), :class:`Image` (a PNG, embedded in the HTML
as a base64 data URI), :class:`Svg` (a figure drawn as SVG, inline in the HTML) and
:class:`Animation`.

Text: a string is read as a little markup, the same in both writers: ```code``` and
``**bold**``. The spans :class:`Code`, :class:`Link`, :class:`Literal` (a user's text:
nothing of it is read as markup, in Markdown or in HTML), :class:`Break` and
:class:`Span` (parts in a row) build text from parts that must not be read.

An :class:`Animation` is the decimated poses of a run
(:func:`runtime.results.animation.animation_frames`) drawn on an HTML canvas by a small
script in the page (:data:`PLAYER_JS`: robots with headings, the formation links,
trails, the time; an overview and a close-up around the team's centre; a click pauses
it); in Markdown it links the run's video when there is one.
"""

from __future__ import annotations

import base64
import html
import json
import os
from dataclasses import dataclass
from pathlib import Path

from runtime.base.user_text import markdown_literal, markdown_quote


@dataclass(frozen=True)
class Code:
    """A code span, shown as written."""

    text: str


@dataclass(frozen=True)
class Literal:
    """A user's text (a name, a reason, a file name): shown as typed, nothing of it read
    as markup or as HTML."""

    text: str


@dataclass(frozen=True)
class Link:
    """A link to ``href`` (a relative path of the report's folder, say)."""

    text: Text
    href: str


@dataclass(frozen=True)
class Break:
    """A line break (inside a table cell too)."""


@dataclass(frozen=True)
class Span:
    """Text of several parts, in a row."""

    parts: tuple[Text, ...]


Text = str | Code | Literal | Link | Break | Span


def span(*parts: Text) -> Span:
    """:class:`Span` of ``parts``."""
    return Span(parts)


@dataclass(frozen=True)
class Heading:
    text: Text
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    text: Text


@dataclass(frozen=True)
class Bullets:
    items: tuple[Text, ...]


@dataclass(frozen=True)
class Table:
    header: tuple[Text, ...]
    rows: tuple[tuple[Text, ...], ...]


@dataclass(frozen=True)
class Quote:
    """A user's free text (a description), quoted: every line of it literal."""

    text: str


@dataclass(frozen=True)
class Image:
    path: Path
    caption: str


@dataclass(frozen=True)
class Animation:
    """A run's formation moving: ``frames`` of :func:`runtime.results.animation.animation_frames`;
    ``video`` an MP4 or GIF of it, linked from the Markdown, when there is one."""

    frames: dict
    caption: str
    video: Path | None = None


@dataclass(frozen=True)
class Svg:
    """A figure drawn as SVG (``<svg ...>...</svg>``), inline in the HTML."""

    svg: str
    caption: str = ""


Block = Heading | Paragraph | Bullets | Table | Quote | Image | Svg | Animation


def _md(text: Text) -> str:
    """``text`` in Markdown."""
    if isinstance(text, str):
        return text
    if isinstance(text, Code):
        fence = "``" if "`" in text.text else "`"
        pad = " " if fence == "``" else ""
        return f"{fence}{pad}{text.text}{pad}{fence}"
    if isinstance(text, Literal):
        return markdown_literal(text.text)
    if isinstance(text, Link):
        return f"[{_md(text.text)}](<{text.href.replace('>', '%3E')}>)"
    if isinstance(text, Break):
        return "<br>"
    return "".join(_md(part) for part in text.parts)


def to_markdown(blocks: list[Block], base: Path = Path(".")) -> str:
    """Markdown, with images linked relative to ``base`` (the report's folder)."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + _md(b.text), ""]
        elif isinstance(b, Paragraph):
            out += [_md(b.text), ""]
        elif isinstance(b, Bullets):
            out += [f"- {_md(item)}" for item in b.items] + [""]
        elif isinstance(b, Table):
            out.append("| " + " | ".join(_md(h) for h in b.header) + " |")
            out.append("|" + "---|" * len(b.header))
            out += ["| " + " | ".join(_md(c) for c in row) + " |" for row in b.rows]
            out.append("")
        elif isinstance(b, Quote):
            quoted = markdown_quote(b.text)
            out += [quoted, ""] if quoted else []
        elif isinstance(b, Svg):
            out += [f"*{b.caption or 'a figure'}: in the HTML page*", ""]
        elif isinstance(b, Image):
            rel = os.path.relpath(b.path, base)
            out += [f"![{b.caption}]({rel})", "", f"*{b.caption}*", ""]
        elif isinstance(b, Animation):
            if b.video is not None:
                out += [f"[{b.caption} ({b.video.suffix[1:].upper()})]"
                        f"({os.path.relpath(b.video, base)})", ""]  # fmt: skip
            else:
                out += [f"*{b.caption}: animated in report.html*", ""]
    return "\n".join(out).rstrip() + "\n"


_CSS = (
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
    "table{border-collapse:collapse;margin:0.5em 0 1.2em}"
    "td,th{border:1px solid #bbb;padding:2px 8px;text-align:left}"
    "th{background:#eee}img{max-width:100%}figcaption{font-style:italic;margin-bottom:1.5em}"
    "code{background:#f4f4f4}"
    "canvas.formation-animation{max-width:100%;height:auto;border:1px solid #ccc;cursor:pointer}"
    ".table-wrap{overflow-x:auto;max-width:100%}"
)

#: The canvas player of :class:`Animation` (one script per page, for every canvas).
PLAYER_JS = """
(function () {
  function draw(cv, d, j) {
    var g = cv.getContext("2d"), W = cv.width, H = cv.height, q = d.q[j], r = d.radius;
    g.fillStyle = "#fff"; g.fillRect(0, 0, W, H);
    var b = d.bounds, ow = W * 0.6, views = [], half = d.half;
    var s0 = Math.min((ow - 20) / (b[1] - b[0]), (H - 40) / (b[3] - b[2]));
    var top = 30, bottom = H - 10, ch = s0 * (b[3] - b[2]);  // centred in its half
    views.push({x: 10 + ((ow - 20) - s0 * (b[1] - b[0])) / 2, y: (top + bottom + ch) / 2, s: s0,
                ox: b[0], oy: b[2], cx: 0, cy: 0, w: ow});
    var s1 = Math.min(W - ow - 20, H - 40) / (2 * half);
    views.push({x: ow + 10 + (W - ow - 20) / 2, y: H / 2 + 10, s: s1, ox: 0, oy: 0,
                cx: d.centre[j][0], cy: d.centre[j][1], w: W - ow, close: true});
    views.forEach(function (v, vi) {
      function X(x) { return v.x + v.s * (x - v.cx - v.ox); }
      function Y(y) { return v.y - v.s * (y - v.cy - v.oy); }
      g.save(); g.beginPath();
      g.rect(vi ? ow : 0, 20, v.w, H - 20); g.clip();
      g.strokeStyle = "#ddd"; g.lineWidth = 1; g.strokeRect(vi ? ow + 2 : 2, 22, v.w - 4, H - 24);
      for (var k = 0; k < q.length; k++) {
        g.strokeStyle = d.colours[k]; g.globalAlpha = 0.5; g.lineWidth = 1; g.beginPath();
        for (var m = 0; m <= j; m++) {
          var p = d.q[m][k], cx = vi ? d.centre[m][0] - d.centre[j][0] : 0,
              cy = vi ? d.centre[m][1] - d.centre[j][1] : 0;
          var px = X(p[0] - cx), py = Y(p[1] - cy);
          if (m === 0) g.moveTo(px, py); else g.lineTo(px, py);
        }
        g.stroke(); g.globalAlpha = 1;
      }
      g.setLineDash([4, 3]); g.strokeStyle = "#000"; g.lineWidth = 1;
      d.leader_index.forEach(function (li, f) {
        g.beginPath(); g.moveTo(X(q[li][0]), Y(q[li][1]));
        g.lineTo(X(q[f + 1][0]), Y(q[f + 1][1])); g.stroke();
      });
      g.setLineDash([]);
      for (var k2 = 0; k2 < q.length; k2++) {
        var x = q[k2][0], y = q[k2][1], th = q[k2][2], R = Math.max(v.s * r, 2);
        g.strokeStyle = d.colours[k2]; g.lineWidth = 2; g.beginPath();
        g.arc(X(x), Y(y), R, 0, 2 * Math.PI); g.stroke(); g.beginPath();
        g.moveTo(X(x), Y(y));
        g.lineTo(X(x) + 1.8 * R * Math.cos(th), Y(y) - 1.8 * R * Math.sin(th));
        g.stroke();
      }
      g.restore();
    });
    g.fillStyle = "#000"; g.font = "13px monospace";
    g.fillText("t = " + d.t[j].toFixed(2) + " s   " + d.scenario + ", " + d.controller, 8, 15);
    g.fillText("close-up around the team's centre", ow + 8, 15);
  }
  function start(cv) {
    var d = JSON.parse(cv.getAttribute("data-frames")), j = 0, paused = false;
    d.centre = d.q.map(function (q) {
      var sx = 0, sy = 0; q.forEach(function (p) { sx += p[0]; sy += p[1]; });
      return [sx / q.length, sy / q.length];
    });
    var half = 0;
    d.q.forEach(function (q, m) { q.forEach(function (p) {
      half = Math.max(half, Math.abs(p[0] - d.centre[m][0]), Math.abs(p[1] - d.centre[m][1]));
    }); });
    d.half = half + 3 * d.radius;
    cv.addEventListener("click", function () { paused = !paused; });
    function tick() {  // 20 frames per second, on timers (they run in background tabs too)
      if (!paused) {
        draw(cv, d, j); cv.setAttribute("data-frame", String(j));
        j = (j + 1) % d.t.length;
      }
      window.setTimeout(tick, 50);
    }
    draw(cv, d, 0); cv.setAttribute("data-frame", "0"); cv.setAttribute("data-state", "playing");
    j = 1 % d.t.length;
    window.setTimeout(tick, 50);
  }
  Array.prototype.forEach.call(document.querySelectorAll("canvas.formation-animation"), start);
})();
"""


def _inline(text: Text) -> str:
    """``text`` in HTML: a string escaped, then its ``code`` spans and **bold** rendered
    as in the Markdown; the spans as they say."""
    if not isinstance(text, str):
        return _html_span(text)
    parts = html.escape(text).split("`")
    for i in range(1, len(parts), 2):
        parts[i] = f"<code>{parts[i]}</code>"
    joined = "".join(parts)
    bold = joined.split("**")
    for i in range(1, len(bold), 2):
        bold[i] = f"<b>{bold[i]}</b>"
    return "".join(bold)


def _html_span(text: Code | Literal | Link | Break | Span) -> str:
    if isinstance(text, Code):
        return f"<code>{html.escape(text.text)}</code>"
    if isinstance(text, Literal):
        return html.escape(text.text)
    if isinstance(text, Link):
        return f'<a href="{html.escape(text.href, quote=True)}">{_inline(text.text)}</a>'
    if isinstance(text, Break):
        return "<br>"
    return "".join(_inline(part) for part in text.parts)


def plain(text: Text) -> str:
    """``text`` without its markup: what a title or an anchor is made of."""
    if isinstance(text, str):
        return text
    if isinstance(text, (Code, Literal)):
        return text.text
    if isinstance(text, Link):
        return plain(text.text)
    if isinstance(text, Break):
        return " "
    return "".join(plain(part) for part in text.parts)


def _anchor(text: Text) -> str:
    """A heading's id: its first word, lower case, letters, digits and '-' only
    (``line-circle (§4.1, ...)`` -> ``line-circle``)."""
    word = plain(text).split(" ")[0].lower()
    return "".join(c for c in word if c.isascii() and (c.isalnum() or c == "-")) or "section"


def to_html(blocks: list[Block], title: str, css: str = _CSS) -> str:
    """One self-contained HTML page (figures embedded), styled by ``css``."""
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{css}</style></head><body>",
    ]
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f'<h{b.level} id="{_anchor(b.text)}">{_inline(b.text)}</h{b.level}>')
        elif isinstance(b, Paragraph):
            out.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
            body = "".join(
                "<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in row) + "</tr>" for row in b.rows
            )
            out.append(f'<div class="table-wrap"><table><tr>{head}</tr>{body}</table></div>')
        elif isinstance(b, Quote):
            lines = "<br>".join(html.escape(line) for line in b.text.strip().splitlines())
            out.append(f"<blockquote>{lines}</blockquote>")
        elif isinstance(b, Svg):
            caption = f"<figcaption>{_inline(b.caption)}</figcaption>" if b.caption else ""
            out.append(f"<figure>{b.svg}{caption}</figure>")
        elif isinstance(b, Image):
            data = base64.b64encode(Path(b.path).read_bytes()).decode("ascii")
            out.append(
                f'<figure><img alt="{html.escape(b.caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline(b.caption)}</figcaption></figure>"
            )
        elif isinstance(b, Animation):
            data = html.escape(json.dumps(b.frames, separators=(",", ":")), quote=True)
            out.append(
                f'<figure><canvas class="formation-animation" width="900" height="380" '
                f'data-frames="{data}"></canvas>'
                f"<figcaption>{_inline(b.caption)} (click to pause)</figcaption></figure>"
            )
    if any(isinstance(b, Animation) for b in blocks):
        out.append(f"<script>{PLAYER_JS}</script>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"

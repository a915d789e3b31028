"""report.html: a campaign's results on one self-contained page (inline SVG, no links out).

Sections: the success rate of every controller per grid point (with the Wilson 95 %
interval) and the paired win rates (:mod:`runtime.campaign.summary`); a box plot per
metric of ``compare`` over the grid points (completed runs, log scale); the success rate
against each grid axis (the other axes pooled); a heat map of the success rate over the
two axes when the grid has two; the worst draws of each controller (failed first, then
the largest first metric of ``compare``), each with its scenario file under ``worst/``
and the ``formation simulate`` command that re-runs it. Figures are drawn with
matplotlib's Agg-free SVG canvas into the page. The page is written by the one document
writer, :mod:`runtime.base.markup`: every name and text a campaign or a run brings is
literal there, escaped.
"""

from __future__ import annotations

import io
import math
import shlex
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure

from runtime.base.markup import (
    Block,
    Break,
    Code,
    Heading,
    Link,
    Literal,
    Paragraph,
    Svg,
    Table,
    Text,
    span,
    to_html,
)
from runtime.campaign.plan import Draw, grid_points, point_label
from runtime.campaign.spec import Campaign
from runtime.campaign.summary import score, succeeded, wilson
from runtime.results.figures import CONTROLLER_COLOURS, CONTROLLER_LABELS

WORST_DIR = "worst"


def _svg(fig: Figure) -> str:
    buf = io.StringIO()
    FigureCanvasSVG(fig).print_svg(buf)
    text = buf.getvalue()
    return text[text.index("<svg") :]


def controller_colour(c: str, j: int) -> str:
    return CONTROLLER_COLOURS.get(c, f"C{j}")


def _label(c: str) -> str:
    return CONTROLLER_LABELS.get(c, c)


def _both_failed(w: dict) -> str:
    """The draws left out of a win rate because both runs failed: their count and names."""
    n = int(w.get("both_failed", 0))
    if not n:
        return "0"
    names = ", ".join(w.get("both_failed_draws", []))
    more = n - len(w.get("both_failed_draws", []))
    return f"{n} ({names}{', ...' if more > 0 else ''})"


def _fmt(x: object, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _box_plots(campaign: Campaign, rows: list[dict], labels: list[str]) -> list[str]:
    out = []
    n_c = len(campaign.controllers)
    for metric in campaign.compare:
        fig = Figure(figsize=(max(6.0, 0.9 * len(labels) * n_c), 3.6))
        ax = fig.add_subplot()
        width = 0.8 / n_c
        any_data = False
        for j, c in enumerate(campaign.controllers):
            data, pos = [], []
            for g in range(len(labels)):
                vals = [
                    r[metric]
                    for r in rows
                    if r["controller"] == c
                    and int(r["point"]) == g
                    and r.get("completed")
                    and not r.get("error")
                    and r.get(metric) is not None
                    and np.isfinite(r[metric])
                    and r[metric] > 0
                ]
                if vals:
                    data.append(vals)
                    pos.append(g + (j - (n_c - 1) / 2) * width)
            if data:
                any_data = True
                box = ax.boxplot(
                    data, positions=pos, widths=width * 0.9, patch_artist=True, showfliers=True
                )
                for patch in box["boxes"]:
                    patch.set_facecolor(controller_colour(c, j))
                    patch.set_alpha(0.6)
                ax.plot([], [], color=controller_colour(c, j), lw=6, alpha=0.6, label=_label(c))
        if not any_data:
            continue
        ax.set_yscale("log")
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=7)
        ax.set_ylabel(f"{metric} (worst follower)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(_svg(fig))
    return out


def _success_counts(campaign: Campaign, rows: list[dict]) -> dict[tuple[int, str], tuple[int, int]]:
    counts: dict[tuple[int, str], list[int]] = {}
    for r in rows:
        k = (int(r["point"]), r["controller"])
        c = counts.setdefault(k, [0, 0])
        c[0] += succeeded(r, campaign.success)
        c[1] += 1
    return {k: (v[0], v[1]) for k, v in counts.items()}


def _axis_plots(campaign: Campaign, rows: list[dict]) -> list[str]:
    points = grid_points(campaign)
    counts = _success_counts(campaign, rows)
    out = []
    for key, values in campaign.grid.items():
        fig = Figure(figsize=(5.5, 3.4))
        ax = fig.add_subplot()
        xs = np.arange(len(values))
        for j, c in enumerate(campaign.controllers):
            rates, lo, hi = [], [], []
            for v in values:
                k = n = 0
                for g, p in enumerate(points):
                    if p[key] == v:
                        kk, nn = counts.get((g, c), (0, 0))
                        k, n = k + kk, n + nn
                rate = k / n if n else math.nan
                a, b = wilson(k, n)
                rates.append(rate)
                lo.append(max(rate - a, 0.0) if n else 0.0)
                hi.append(max(b - rate, 0.0) if n else 0.0)
            ax.errorbar(
                xs, rates, yerr=[lo, hi], marker="o", capsize=3, label=_label(c),
                color=controller_colour(c, j),
            )  # fmt: skip
        ax.set_xticks(xs)
        ax.set_xticklabels([point_label({key: v}).split("=", 1)[1] for v in values])
        ax.set_xlabel(key)
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(_svg(fig))
    return out


def _heat_maps(campaign: Campaign, rows: list[dict]) -> str | None:
    if len(campaign.grid) != 2:
        return None
    (k1, v1), (k2, v2) = campaign.grid.items()
    counts = _success_counts(campaign, rows)
    n_c = len(campaign.controllers)
    fig = Figure(figsize=(3.6 * n_c + 0.8, 3.4))
    axes = [fig.add_subplot(1, n_c, j + 1) for j in range(n_c)]
    image = None
    for ax, c in zip(axes, campaign.controllers, strict=True):
        grid = np.full((len(v1), len(v2)), np.nan)
        for i in range(len(v1)):
            for j in range(len(v2)):
                k, n = counts.get((i * len(v2) + j, c), (0, 0))
                grid[i, j] = k / n if n else np.nan
                if n:
                    ax.text(j, i, f"{k / n:.2f}", ha="center", va="center", fontsize=7)
        image = ax.imshow(grid, vmin=0, vmax=1, cmap="RdYlGn", origin="lower", aspect="auto")
        ax.set_title(_label(c), fontsize=9)
        ax.set_xticks(range(len(v2)))
        ax.set_xticklabels([point_label({k2: v}).split("=", 1)[1] for v in v2], fontsize=7)
        ax.set_yticks(range(len(v1)))
        ax.set_yticklabels([point_label({k1: v}).split("=", 1)[1] for v in v1], fontsize=7)
        ax.set_xlabel(k2, fontsize=8)
        ax.set_ylabel(k1, fontsize=8)
    if image is not None:
        fig.colorbar(image, ax=axes, label="success rate")
    return _svg(fig)


def worst_rows(campaign: Campaign, rows: list[dict], controller: str) -> list[dict]:
    """The ``worst`` rows of ``controller``: failed first, then the largest first metric."""
    mine = [r for r in rows if r["controller"] == controller]
    metric = campaign.compare[0]

    def badness(r: dict) -> tuple:
        s = score(r, metric)
        return (succeeded(r, campaign.success), -s if math.isfinite(s) else -math.inf)

    return sorted(mine, key=badness)[: campaign.worst]


def write_worst(
    campaign: Campaign, rows: list[dict], plan: dict[int, Draw], folder: Path, shown: Path
) -> list[dict]:
    """Write the worst draws' scenario files into ``folder/worst/``; what the page lists."""
    listed = []
    for c in campaign.controllers:
        for r in worst_rows(campaign, rows, c):
            g, d = int(r["point"]), int(r["draw"])
            draw = plan[g * campaign.draws + d]
            name = f"g{g}-d{d}.toml"
            path = folder / WORST_DIR / name
            path.parent.mkdir(exist_ok=True)
            if not path.exists():
                head = (
                    f"# Draw {d} of grid point {g} ({point_label(grid_points(campaign)[g])}) "
                    f"of campaign {campaign.name!r}, seed {draw.seed}.\n"
                )
                path.write_text(head.replace("\n", " ").rstrip() + "\n" + draw.scenario_text)
            command = shlex.join(
                ["formation", "simulate", str(shown / WORST_DIR / name), "--controller", c]
                + ["--backend", campaign.backend]
            )
            listed.append({"row": r, "file": f"{WORST_DIR}/{name}", "command": command})
    return listed


#: The page's style: numbers right-aligned, figures as wide as the page.
CSS = (
    "body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;"
    "color:#222}table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #ccc;"
    "padding:2px 6px;font-size:13px;text-align:right}th{background:#f3f3f3}"
    "code{background:#f6f6f6;padding:1px 3px;font-size:12px}svg{max-width:100%;height:auto}"
    "figure{margin:0}.table-wrap{overflow-x:auto;max-width:100%}"
)


def _interval(rate: object, ci: list | tuple) -> str:
    return f"{_fmt(rate)} [{_fmt(ci[0], 2)}, {_fmt(ci[1], 2)}]"


def blocks(campaign: Campaign, rows: list[dict], summary: dict, worst: list[dict]) -> list[Block]:
    """The page, as blocks of :mod:`runtime.base.markup` (every name and text of the
    campaign's or of a run's is :class:`~runtime.base.markup.Literal`)."""
    labels = [p["label"] for p in summary["points"]]
    controllers = ", ".join(_label(c) for c in campaign.controllers)
    success = ", ".join(f"{k} <= {v:g}" for k, v in campaign.success.items())
    out: list[Block] = [
        Heading(span("Campaign ", Literal(campaign.name)), 1),
        Paragraph(
            span(
                "Scenario ",
                Code(campaign.scenario_name),
                ", controllers ",
                Literal(controllers),
                f", {campaign.draws} draws per grid point, {len(labels)} grid point(s), "
                f"{summary['runs']} runs ({summary.get('errors', 0)} with an error), seed "
                f"{campaign.seed}, backend ",
                Literal(campaign.backend),
                ". A run holds the formation when it completed and its worst follower meets ",
                Literal(success),
                ".",
            )
        ),  # fmt: skip
        Heading("Success rate"),
    ]
    body: list[tuple[Text, ...]] = []
    for p in summary["points"]:
        cells: list[Text] = [Literal(p["label"])]
        for c in campaign.controllers:
            b = p["controllers"][c]
            cells.append(_interval(b["success_rate"], b["success_ci95"] or [None, None]))
        body.append(tuple(cells))
    header: tuple[Text, ...] = ("grid point", *(Literal(_label(c)) for c in campaign.controllers))
    out.append(Table(header, tuple(body)))
    out.append(Heading("Paired win rates (lower metric wins; Wilson 95 % interval)"))
    body = []
    for p in [*summary["points"], {"label": "all points", **summary["overall"]}]:
        for w in p["paired"]:
            body.append(
                (
                    Literal(p["label"]),
                    Literal(f"{_label(w['a'])} vs {_label(w['b'])}"),
                    Literal(w["metric"]),
                    str(w["draws"]),
                    _interval(w["win_rate"], w["ci95"]),
                    Literal(_both_failed(w)),
                )
            )
    if body:
        paired: tuple[Text, ...] = (
            "grid point", "pair", "metric", "draws", "win rate of the first", "both failed",
        )  # fmt: skip
        out.append(Table(paired, tuple(body)))
    out.append(Heading("Metrics per grid point"))
    out += [Svg(svg) for svg in _box_plots(campaign, rows, labels)]
    if campaign.grid:
        out.append(Heading("Success rate against each grid axis"))
        out += [Svg(svg) for svg in _axis_plots(campaign, rows)]
    heat = _heat_maps(campaign, rows)
    if heat:
        out += [Heading("Success rate over the two grid axes"), Svg(heat)]
    if worst:
        out.append(Heading("Worst draws"))
        metric = campaign.compare[0]
        body = []
        for w in worst:
            r = w["row"]
            why = str(r.get("error") or r.get("stop_reason") or "")[:300]
            body.append(
                (
                    Literal(_label(str(r["controller"]))),
                    Literal(labels[int(r["point"])]),
                    str(r["draw"]),
                    str(r["seed"]),
                    "yes" if succeeded(r, campaign.success) else "no",
                    Literal(_fmt(r.get(metric))),
                    Literal(why),
                    span(Link(Literal(w["file"]), w["file"]), Break(), Code(w["command"])),
                )
            )
        head = ("controller", "grid point", "draw", "seed", "holds", Literal(metric),
                "stop / error", "re-run")  # fmt: skip
        out.append(Table(head, tuple(body)))
    return out


def render(campaign: Campaign, rows: list[dict], summary: dict, worst: list[dict]) -> str:
    """The page's HTML (:func:`blocks`, written by :func:`runtime.base.markup.to_html`)."""
    return to_html(blocks(campaign, rows, summary, worst), f"Campaign {campaign.name}", CSS)


def write_report(
    campaign: Campaign,
    rows: list[dict],
    summary: dict,
    plan: dict[int, Draw],
    folder: Path,
    shown: Path | None = None,
) -> list[dict]:
    """report.html and the worst draws' scenario files into ``folder``; the worst draws."""
    worst = write_worst(campaign, rows, plan, folder, shown or folder)
    (folder / "report.html").write_text(render(campaign, rows, summary, worst), encoding="utf-8")
    return worst

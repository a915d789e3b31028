"""summary.json: success rates, metric quantiles and paired win rates of a campaign.

Per grid point and controller (and ``overall``, every grid point pooled):

- ``success_rate``: the share of its runs that hold the formation
  (:func:`succeeded`: completed, no error, each ``[success]`` bound met by the worst
  follower), with the Wilson score 95 % interval ``success_ci95``;
- ``quantiles``: per metric (worst follower), the 5, 25, 50, 75 and 95 % quantiles and
  the mean over the completed runs (linear interpolation, :func:`numpy.quantile`);
- ``paired``: for each ordered pair of controllers (a, b) and each metric of
  ``compare``, the win rate of a over b over the draws both ran: a wins a draw when its
  score is lower, a tie counts one half; a run that did not complete (or whose metric is
  not a number) fails: it loses to a run that did not fail. A draw where both runs
  failed compares nothing: it is left out of the win rate (``compared`` is the rest of
  ``draws``) and counted apart in ``both_failed``, with the first
  :data:`NAMED_FAILURES` such draws named ``g<point>-d<draw>`` in ``both_failed_draws``.
  The 95 % interval is the Wilson score interval of the wins over the compared draws
  (:func:`win_rate`).
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from runtime.campaign.plan import grid_points, point_label
from runtime.campaign.spec import Campaign, metric_names

#: Draws named in ``both_failed_draws`` (the count is always whole).
NAMED_FAILURES = 20
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
#: z of the two-sided 95 % normal interval
Z95 = 1.959963984540054


def succeeded(row: dict, bounds: dict[str, float]) -> bool:
    """The run completed without error and meets every bound (module docstring)."""
    if not row.get("completed") or row.get("error"):
        return False
    for name, bound in bounds.items():
        value = row.get(name)
        if value is None or not value <= bound:
            return False
    return True


def wilson(k: float, n: int) -> tuple[float, float]:
    """The Wilson score 95 % interval of ``k`` successes in ``n`` trials."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + Z95**2 / n
    mid = (p + Z95**2 / (2 * n)) / den
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / den
    return (max(0.0, mid - half), min(1.0, mid + half))


def score(row: dict, metric: str) -> float:
    """The paired comparison's score: the metric of a completed run, else +inf."""
    value = row.get(metric)
    if not row.get("completed") or row.get("error") or value is None or math.isnan(value):
        return math.inf
    return float(value)


def win_rate(a: list[float], b: list[float]) -> tuple[float, tuple[float, float]]:
    """Win rate of ``a`` over ``b`` (paired scores) and its Wilson score 95 % interval
    (:func:`wilson` of the wins, a tie counting one half, over the draws): a binomial
    interval, which stays an interval when every draw is won (8 of 8: 67.6-100 %)."""
    sa, sb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    wins = np.where(sa < sb, 1.0, np.where(sa == sb, 0.5, 0.0))
    if wins.size == 0:
        return math.nan, (math.nan, math.nan)
    return float(wins.mean()), wilson(float(wins.sum()), int(wins.size))


def _quantiles(rows: list[dict], metrics: tuple[str, ...]) -> dict[str, dict[str, float | None]]:
    out: dict[str, dict[str, float | None]] = {}
    done = [r for r in rows if r.get("completed") and not r.get("error")]
    for name in metrics:
        vals = np.array([r[name] for r in done if r.get(name) is not None], dtype=float)
        vals = vals[~np.isnan(vals)]
        if vals.size == 0:
            empty: dict[str, float | None] = {f"q{int(q * 100):02d}": None for q in QUANTILES}
            out[name] = empty | {"mean": None}
            continue
        qs = np.quantile(vals, QUANTILES)
        out[name] = {f"q{int(q * 100):02d}": float(v) for q, v in zip(QUANTILES, qs, strict=True)}
        out[name]["mean"] = float(vals.mean())
    return out


def _controller_block(rows: list[dict], campaign: Campaign, metrics: tuple[str, ...]) -> dict:
    ok = sum(succeeded(r, campaign.success) for r in rows)
    n = len(rows)
    return {
        "runs": n,
        "completed": sum(bool(r.get("completed")) and not r.get("error") for r in rows),
        "errors": sum(bool(r.get("error")) for r in rows),
        "successes": ok,
        "success_rate": ok / n if n else None,
        "success_ci95": list(wilson(ok, n)) if n else None,
        "quantiles": _quantiles(rows, metrics),
    }


def _paired(by: dict[str, dict[tuple, dict]], campaign: Campaign) -> list[dict]:
    out: list[dict] = []
    for i, a in enumerate(campaign.controllers):
        for b in campaign.controllers[i + 1 :]:
            common = sorted(set(by[a]) & set(by[b]))
            for metric in campaign.compare:
                scores = [(score(by[a][k], metric), score(by[b][k], metric)) for k in common]
                failed = [k for k, (x, y) in zip(common, scores, strict=True) if x == y == math.inf]
                kept = [(x, y) for x, y in scores if not x == y == math.inf]
                rate, ci = win_rate([x for x, _ in kept], [y for _, y in kept])
                out.append(
                    {
                        "a": a,
                        "b": b,
                        "metric": metric,
                        "draws": len(common),
                        "compared": len(kept),
                        "both_failed": len(failed),
                        "both_failed_draws": [f"g{g}-d{d}" for g, d in failed[:NAMED_FAILURES]],
                        "win_rate": rate,
                        "ci95": list(ci),
                    }
                )
    return out


def summarise(campaign: Campaign, rows: list[dict], extra: dict | None = None) -> dict:
    """summary.json of ``rows`` (every row of the campaign; module docstring)."""
    metrics = metric_names()
    points = grid_points(campaign)
    by_point: dict[int, list[dict]] = defaultdict(list)
    for r in rows:
        by_point[int(r["point"])].append(r)
    blocks = []
    for g, values in enumerate(points):
        mine = by_point.get(g, [])
        by: dict[str, dict[tuple, dict]] = {c: {} for c in campaign.controllers}
        for r in mine:
            if r["controller"] in by:
                by[r["controller"]][(g, int(r["draw"]))] = r
        blocks.append(
            {
                "index": g,
                "label": point_label(values),
                "values": {k: (list(v) if isinstance(v, tuple) else v) for k, v in values.items()},
                "controllers": {
                    c: _controller_block(list(by[c].values()), campaign, metrics)
                    for c in campaign.controllers
                },
                "paired": _paired(by, campaign),
            }
        )
    pooled: dict[str, dict[tuple, dict]] = {c: {} for c in campaign.controllers}
    for r in rows:
        if r["controller"] in pooled:
            pooled[r["controller"]][(int(r["point"]), int(r["draw"]))] = r
    return {
        "campaign": campaign.name,
        "scenario": campaign.scenario_name,
        "controllers": list(campaign.controllers),
        "draws": campaign.draws,
        "seed": campaign.seed,
        "grid": {
            k: [list(v) if isinstance(v, tuple) else v for v in vs]
            for k, vs in campaign.grid.items()
        },
        "success": {"completed": True, "worst_follower_at_most": dict(campaign.success)},
        "compare": list(campaign.compare),
        "runs": len(rows),
        "errors": sum(bool(r.get("error")) for r in rows),
        "points": blocks,
        "overall": {
            "controllers": {
                c: _controller_block(list(pooled[c].values()), campaign, metrics)
                for c in campaign.controllers
            },
            "paired": _paired(pooled, campaign),
        },
    } | (extra or {})

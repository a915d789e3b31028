"""The tables and claims of docs/robustness.md, from a run of a shipped campaign.

Runs ``formation campaign NAME`` (``robustness``, ``robustness-delta``,
``robustness-delay`` or ``robustness-noise``, runtime/campaigns/) into a temporary
folder, or reads the ``runs.parquet`` and ``summary.json`` of ``--from DIR``, and prints
the doc's section of that campaign: the success counts and Wilson 95 % intervals
(summary.json), the metric quantiles (summary.json; the largest peak from
runs.parquet), the paired wins of R-A SMC over SMC on the second-half RMS of ``e_l`` and
``e_psi`` (worst follower; a run that did not complete loses, a tie counts one half, a
draw both failed is left out: runtime/campaign/summary.py) and the ratios and failure
causes the doc quotes (runs.parquet). Every number of the doc's blocks is one this
prints, in the same order.

Run: ``.venv/bin/python tests/benchmarks/robustness_tables.py robustness [--from DIR]``
(the campaign itself: ``formation campaign robustness``, a few minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

RA, SMC = "ra-smc", "smc"
NAMES = {RA: "R-A SMC", SMC: "SMC"}
#: the [success] bounds of the four campaign files
PEAK_L, PEAK_PSI = 0.02, 0.1


def fmt(x: float) -> str:
    """Two significant digits, as the doc writes them (``7.9e-5``, ``0.105``)."""
    if x == 0:
        return "0"
    if 0.1 <= abs(x) < 1000:
        return f"{x:.3g}"
    mant, exp = f"{x:.1e}".split("e")
    return f"{mant}e{int(exp)}"


def pct(x: float, digits: int = 1) -> str:
    """A share in per cent, trailing zeros dropped (``94.2``, ``100``, ``73``)."""
    text = f"{100 * x:.{digits}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def load(name: str, src: Path | None) -> tuple[dict, list[dict]]:
    """(summary.json, rows of runs.parquet) of campaign ``name``."""
    if src is None:
        exe = Path(sys.executable).with_name("formation")
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / name
            subprocess.run(
                [str(exe), "campaign", name, "--out", str(out)],
                check=True,
                stdout=subprocess.DEVNULL,
                timeout=3000,
            )
            return load(name, out)
    summary = json.loads((src / "summary.json").read_text(encoding="utf-8"))
    return summary, pq.read_table(src / "runs.parquet").to_pylist()


def ok(row: dict) -> bool:
    return bool(row["completed"]) and not row["error"]


def held(row: dict) -> bool:
    return ok(row) and row["peak_l"] <= PEAK_L and row["peak_psi"] <= PEAK_PSI


def score(row: dict, metric: str) -> float:
    v = row[metric]
    return float(v) if ok(row) and v is not None and not math.isnan(v) else math.inf


def pairs(rows: list[dict], point: int | None = None) -> list[tuple[dict, dict]]:
    """(R-A SMC row, SMC row) of every draw (of ``point``, else of every point)."""
    by: dict[tuple[str, int, int], dict] = {}
    for r in rows:
        by[(r["controller"], int(r["point"]), int(r["draw"]))] = r
    keys = sorted({(g, d) for c, g, d in by if point is None or g == point})
    return [(by[(RA, g, d)], by[(SMC, g, d)]) for g, d in keys]


def wins(pp: list[tuple[dict, dict]], metric: str) -> tuple[float, int]:
    """(wins of R-A SMC, compared draws) on ``metric``."""
    w, n = 0.0, 0
    for a, b in pp:
        sa, sb = score(a, metric), score(b, metric)
        if sa == sb == math.inf:
            continue
        n += 1
        w += 1.0 if sa < sb else (0.5 if sa == sb else 0.0)
    return w, n


def count(x: float) -> str:
    return f"{x:g}"


def block(point: dict, c: str) -> dict:
    return point["controllers"][c]


def quant(b: dict, metric: str, q: str) -> float:
    return float(b["quantiles"][metric][q])


def holds(b: dict) -> tuple[int, int]:
    return int(b["successes"]), int(b["runs"])


def cell(b: dict, percent: bool = True) -> str:
    k, n = holds(b)
    return f"{k} / {n}" + (f" ({pct(k / n, 0)} %)" if percent and k < n else "")


def failure_causes(rows: list[dict]) -> dict[str, int]:
    """Of the runs that did not hold: how many stopped, exceeded |e_l| (per follower),
    exceeded |e_psi| (per follower)."""
    out = {"stopped": 0, "l.f2": 0, "l.f3": 0, "psi.f2": 0, "psi.f3": 0}
    for r in rows:
        if held(r):
            continue
        if not ok(r):
            out["stopped"] += 1
            continue
        for f in ("f2", "f3"):
            out[f"l.{f}"] += r[f"peak_l.{f}"] > PEAK_L
            out[f"psi.{f}"] += r[f"peak_psi.{f}"] > PEAK_PSI
    return out


def wins_line(rows: list[dict]) -> str:
    pp = pairs(rows)
    wl, nl = wins(pp, "rms_l")
    wp, np_ = wins(pp, "rms_psi")
    return (
        f"R-A SMC wins {count(wl)} of {nl} paired draws on the RMS e_l, "
        f"{count(wp)} of {np_} on the RMS e_psi"
    )


def paper(summary: dict, rows: list[dict]) -> None:
    over = summary["overall"]["controllers"]
    ra_rows = [r for r in rows if r["controller"] == RA]
    smc_rows = [r for r in rows if r["controller"] == SMC]
    done = sum(ok(r) for r in rows)
    print(f"{len(rows)} runs, {summary['errors']} errors, {done} completed")
    print("| | R-A SMC | SMC |\n|---|---|---|")
    line = "| holds the formation |"
    for c in (RA, SMC):
        k, n = holds(over[c])
        lo, hi = over[c]["success_ci95"]
        line += f" {k} / {n} ({pct(k / n)} %, 95 % CI {pct(lo)}-{pct(hi)} %) |"
    print(line)
    for metric, unit, label in (
        ("rms_l", "m", "RMS `e_l`, second half, worst follower: median / 95 % quantile"),
        ("rms_psi", "rad", "RMS `e_psi`: median / 95 % quantile"),
        ("peak_l", "m", "peak `\\|e_l\\|`, second half: median / 95 % quantile / largest"),
        ("peak_psi", "rad", "peak `\\|e_psi\\|`, second half: median / 95 % quantile / largest"),
    ):
        largest = label.endswith("largest")
        line = f"| {label} |"
        for c, cr in ((RA, ra_rows), (SMC, smc_rows)):
            vals = [quant(over[c], metric, "q50"), quant(over[c], metric, "q95")]
            if largest:
                vals.append(max(r[metric] for r in cr if ok(r)))
            line += " " + " / ".join(fmt(v) for v in vals) + f" {unit} |"
        print(line)
    print(wins_line(rows))
    for p in summary["overall"]["paired"]:
        if p["a"] == RA:
            lo, hi = p["ci95"]
            print(
                f"paired {p['metric']}: win rate {pct(p['win_rate'])} %, Wilson 95 % interval "
                f"[{pct(lo)} %, {pct(hi)} %]; {p['compared']} compared, "
                f"{p['both_failed']} both failed"
            )
    pp = [(a, b) for a, b in pairs(rows) if ok(a) and ok(b)]
    for metric in ("rms_l", "rms_psi"):
        ratio = np.array([b[metric] / a[metric] for a, b in pp])
        print(
            f"SMC / R-A SMC {metric} over {len(pp)} draws: least {ratio.min():.2g} times, "
            f"median {np.median(ratio):.3g} times, largest {ratio.max():.3g} times"
        )
    for c, cr in ((RA, ra_rows), (SMC, smc_rows)):
        failed = [r for r in cr if not held(r)]
        causes = failure_causes(cr)
        print(
            f"{NAMES[c]} does not hold in {len(failed)} draws ({pct(len(failed) / len(cr))} %): "
            f"stopped {causes['stopped']}, "
            f"|e_l| > 0.02 of follower 2 in {causes['l.f2']}, of follower 3 in "
            f"{causes['l.f3']}, |e_psi| > 0.1 of follower 2 in {causes['psi.f2']}, "
            f"of follower 3 in {causes['psi.f3']}"
        )
        if failed and c == SMC:
            for key in ("delta.r3.eps", "delta.r3.eps_prime"):
                print(
                    f"  mean {key} over those draws {np.mean([r[key] for r in failed]):.3f}, "
                    f"over all draws {np.mean([r[key] for r in cr]):.3f}"
                )


def shown(name: str, point: dict) -> str:
    """A grid point as the doc's tables show it (``5 ms``, ``0.5 mm``, ``0.3``)."""
    (value,) = point["values"].values()
    if value == 0:
        return "0"
    if name == "robustness-delay":
        return f"{1000 * value:g} ms"
    if name == "robustness-noise":
        return f"{100 * value:g} cm" if value >= 0.01 else f"{1000 * value:g} mm"
    return f"{value:g}"


#: the first column and the two metrics' columns of a grid campaign's table
HEADERS = {
    "robustness-delta": ("\\|Δ\\| <= x", "RMS `e_l` median", "peak `\\|e_psi\\|` 95 % q."),
    "robustness-delay": ("delay", "RMS `e_psi` median", "peak `\\|e_psi\\|` 95 % q."),
    "robustness-noise": ("σ", "RMS `e_l` median", "peak `\\|e_l\\|` 95 % q."),
}


def sweep(summary: dict, rows: list[dict], metrics: tuple[str, str], unit: str) -> None:
    """A grid campaign: one row per point, then the wins, the stops, the failures."""
    errors, done = summary["errors"], sum(ok(r) for r in rows)
    print(f"{len(rows)} runs, {errors} errors, {done} completed")
    for r in rows:
        if not ok(r):
            print(
                f"  did not complete: {NAMES[r['controller']]} at point {r['point']} "
                f"({shown(summary['campaign'], summary['points'][r['point']])}), draw {r['draw']}: "
                f"{r['stop_reason'] or r['error']} at {r['stop_time'] or math.nan:.1f} s"
            )
    mid, peak = metrics
    u_mid, u_peak = unit.split(",")
    first, col_mid, col_peak = HEADERS[summary["campaign"]]
    print(
        f"| {first} | R-A SMC holds | SMC holds | {col_mid}, R-A SMC / SMC | "
        f"{col_peak}, R-A SMC / SMC |\n|---|---|---|---|---|"
    )
    for point in summary["points"]:
        ra, smc = block(point, RA), block(point, SMC)
        print(
            f"| {shown(summary['campaign'], point)} | {cell(ra)} | {cell(smc)} | "
            f"{fmt(quant(ra, mid, 'q50'))} / {fmt(quant(smc, mid, 'q50'))} {u_mid} | "
            f"{fmt(quant(ra, peak, 'q95'))} / {fmt(quant(smc, peak, 'q95'))} {u_peak} |"
        )
    print(wins_line(rows))
    for point in summary["points"]:
        pp = pairs(rows, point["index"])
        for metric in ("rms_l", "rms_psi"):
            w, n = wins(pp, metric)
            if w < n:
                print(f"  at {shown(summary['campaign'], point)}: {count(w)} of {n} on {metric}")
                for a, b in pp:
                    if score(a, metric) >= score(b, metric):
                        print(
                            f"    draw {a['draw']}: R-A SMC {fmt(a[metric])}, SMC "
                            f"{fmt(b[metric])}, held {held(a)} / {held(b)}"
                        )
    for point in summary["points"]:
        for c in (RA, SMC):
            mine = [r for r in rows if r["controller"] == c and r["point"] == point["index"]]
            bad = [r for r in mine if not held(r)]
            if bad:
                on_l = sum(ok(r) and r["peak_l"] > PEAK_L for r in bad)
                on_psi = sum(ok(r) and r["peak_psi"] > PEAK_PSI for r in bad)
                print(
                    f"  at {shown(summary['campaign'], point)}, {NAMES[c]}: {len(bad)} of "
                    f"{len(mine)} do not hold, {on_l} exceed |e_l| > 0.02, {on_psi} "
                    f"|e_psi| > 0.1"
                )
    name, points = summary["campaign"], summary["points"]
    for c in (SMC, RA):
        rates = [block(p, c)["success_rate"] for p in points]
        low = next((i for i, x in enumerate(rates) if x < 0.5), None)
        if low is not None and low > 0:
            print(
                f"{NAMES[c]} stops holding the formation between {shown(name, points[low - 1])} "
                f"and {shown(name, points[low])}: {pct(rates[low - 1])} % at "
                f"{shown(name, points[low - 1])}, {pct(rates[low])} % at {shown(name, points[low])}"
            )
        elif min(rates) == 1.0:
            k, n = holds(block(points[-1], c))
            lo = block(points[-1], c)["success_ci95"][0]
            a, b = quant(block(points[0], c), peak, "q95"), quant(block(points[-1], c), peak, "q95")
            print(
                f"{NAMES[c]} holds every draw up to {shown(name, points[-1])}: {peak} 95 % "
                f"quantile from {fmt(a)} to {fmt(b)} {u_peak}; {k} / {n} at "
                f"{shown(name, points[-1])} bounds its failure rate below {pct(1 - lo)} % at "
                f"95 % (Wilson)"
            )
    for c in (RA, SMC):
        causes = failure_causes([r for r in rows if r["controller"] == c])
        print(
            f"{NAMES[c]} does not hold: stopped {causes['stopped']}, |e_l| > 0.02 of "
            f"follower 2 {causes['l.f2']}, of follower 3 {causes['l.f3']}, |e_psi| > 0.1 of "
            f"follower 2 {causes['psi.f2']}, of follower 3 {causes['psi.f3']}"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "campaign",
        choices=["robustness", "robustness-delta", "robustness-delay", "robustness-noise"],
    )
    parser.add_argument("--from", dest="src", type=Path, help="a finished campaign's --out")
    parser.add_argument(
        "--wall",
        type=float,
        help="the campaign's measured wall time [s]: print its throughput row instead",
    )
    args = parser.parse_args(argv)
    summary, rows = load(args.campaign, args.src)
    if args.wall is not None:
        busy = np.array([r["wall_time"] for r in rows], dtype=float)
        print(
            f"| {args.campaign} | {len(rows)} | {args.wall:.0f} s | {len(rows) / args.wall:.3g} | "
            f"{np.median(busy):.2f} s | {1000 * (args.wall - busy.sum() / 2) / len(rows):.1f} ms |"
        )
        return 0
    if args.campaign == "robustness":
        paper(summary, rows)
    elif args.campaign == "robustness-delta":
        sweep(summary, rows, ("rms_l", "peak_psi"), "m,rad")
    elif args.campaign == "robustness-delay":
        sweep(summary, rows, ("rms_psi", "peak_psi"), "rad,rad")
        ra_med = [quant(block(p, RA), "rms_psi", "q50") for p in summary["points"]]
        smc_med = [quant(block(p, SMC), "rms_psi", "q50") for p in summary["points"]]
        delay = [1000 * float(*p["values"].values()) for p in summary["points"]]
        slope = np.polyfit(delay, ra_med, 1)[0]
        print(f"R-A SMC's median RMS e_psi grows {1000 * slope:.2g} mrad per ms (fit)")
        for p, a, b in zip(summary["points"], ra_med, smc_med, strict=True):
            print(f"  SMC / R-A SMC median RMS e_psi {b / a:.3g} at {shown(args.campaign, p)}")
    else:
        sweep(summary, rows, ("rms_l", "peak_l"), "m,m")
        first, last = summary["points"][0], summary["points"][-1]
        a, b = quant(block(first, RA), "rms_l", "q50"), quant(block(last, RA), "rms_l", "q50")
        top = max(quant(block(p, RA), "peak_l", "q95") for p in summary["points"])
        rates = [block(p, SMC)["success_rate"] for p in summary["points"]]
        smc = [r for r in rows if r["controller"] == SMC]
        causes = failure_causes(smc)
        print(
            f"R-A SMC's median RMS e_l grows {b / a:.2g} times, from {fmt(a)} to {fmt(b)} m, "
            f"its peak |e_l| 95 % quantile at most {fmt(top)} m; SMC does not hold in "
            f"{sum(not held(r) for r in smc)} runs, {causes['l.f3']} on follower 3's |e_l|; "
            f"of the {summary['draws']} draws at each point it holds "
            f"{pct(min(rates))}-{pct(max(rates))} %"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

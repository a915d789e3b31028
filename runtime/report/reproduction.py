"""The reproduction report: the paper's claims beside our numbers (Markdown + HTML).

The report is a list of sections, each a list of :mod:`runtime.base.markup` blocks: the
audit, the scenarios (tables, figures, an animation of each), the differences from the
paper, then the ``sections`` a caller adds (:func:`build_report`), then the long horizon.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from runtime.base.markup import (
    Animation,
    Block,
    Bullets,
    Heading,
    Image,
    Paragraph,
    Table,
    to_html,
    to_markdown,
)
from runtime.control.sliding_mode import VARIANTS
from runtime.report.reproduce import (
    EXTENSIONS,
    REACHED_L,
    REACHED_PSI,
    TRACKS_BELOW,
    ScenarioResult,
)
from runtime.results.figures import RMS_WINDOW, describe_styles
from runtime.results.metrics import METRIC_LABELS

_STYLES = "{styles}; right of each panel the second half, the window of metrics.json"
_FIGURES = (
    (
        "trajectory",
        "trajectories of R-A SMC: circles are the robots (radius r, a tick for the heading) "
        "at intervals, dashed lines the formation links, squares the start positions",
    ),
    (
        "formation_shape",
        "the formation's shape at six instants in the leader's frame (R-A SMC): circles are "
        "the robots (radius r, numbered, a tick for the heading), dashed lines the links to "
        "each follower's leader, crosses where each follower's castor point should be",
    ),
    (
        "formation_states",
        "l_ik [m] and psi_ik [rad] of every follower (i its leader), desired dashed, and over "
        f"the second half their errors with the RMS; {_STYLES}",
    ),
    (
        "controls",
        "follower inputs alpha [m/s^2], beta [rad/s^2], and over the second half their "
        f"moving RMS over {RMS_WINDOW * 1000:g} ms (the 1 kHz chattering averaged) with the "
        f"chattering index; {_STYLES}",
    ),
    ("sliding_surfaces", "sliding surfaces s_1 [m/s], s_2 [rad/s] and the 3-D s-trajectory"),
    (
        "compensator",
        "d of eq. (8) against the fuzzy estimate d_hat of eq. (13) (R-A SMC), component 1 "
        "[m/s^2] and 2 [rad/s^2]; second half with the d ratio",
    ),
)
#: What the "d ratio" columns mean, said where they appear.
D_RATIO_TEXT = (
    "d ratio q = RMS(d_hat_q - d_q) / RMS(d_q) over the second half, for component q = 1 "
    "(the l channel, m/s^2) and 2 (the psi channel, rad/s^2) of the uncertainty d of "
    "eq. (8) and its fuzzy estimate d_hat of eq. (13): 0 when d_hat tracks d exactly, 1 "
    f"when it does no better than d_hat = 0 (the sole SMC); we say d_hat tracks d below "
    f"{TRACKS_BELOW}."
)


def _yes(b: bool | None) -> str:
    return "-" if b is None else ("yes" if b else "**no**")


def _audit_blocks(audit: dict) -> list[Block]:
    blocks: list[Block] = [
        Heading("1. The audit of the paper's model (`formation check --model paper`)"),
        Paragraph(
            "Identity of eq. (7) re-derived from eq. (1)-(6): residual "
            + ("identically zero (proved exactly)." if audit["residual_zero"] else "**NOT zero**.")
        ),
        Table(
            ("term", "verdict", "max abs. diff., with (2)", "slipping", "note"),
            tuple(
                (
                    name,
                    t["verdict"],
                    _num(t["numeric_constrained"]),
                    _num(t["numeric_slipping"]),
                    t["note"],
                )
                for name, t in audit["terms"].items()
            ),
        ),
    ]
    r4 = audit["remark4"]
    blocks.append(
        Paragraph(
            f"Remark 4: derived det(G) = `{r4['det_G']}`; the printed r/l_ik "
            f"{'holds' if r4['holds'] else '**does not hold**'}."
        )
    )
    blocks.append(Bullets(tuple(r4["conditions"])))
    rows = []
    for s in audit["initial_states"]:
        rows.append(
            (
                s["scenario"],
                str(s["follower"]),
                _pair(s["paper"]),
                _pair(s["computed_castor"]),
                _pair(s["computed_centre"]),
                ", ".join(s["matches"]) or "**none**",
            )
        )
    blocks += [
        Paragraph("Initial states x^0 = [l, psi] of §4, printed vs recomputed with eq. (4)-(6):"),
        Table(
            (
                "scenario",
                "follower",
                "printed",
                "castor offset r",
                "centre to centre",
                "reproduced by",
            ),
            tuple(rows),
        ),
        Paragraph("Transcription findings:"),
        Bullets(tuple(f"{f['equation']}: {f['finding']}" for f in audit["transcription"])),
    ]
    return blocks


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.1e}"


def _pair(v: list[float]) -> str:
    return f"[{v[0]:.4f}, {v[1]:+.4f}]"


def _scenario_blocks(res: ScenarioResult) -> list[Block]:
    sc = res.scenario
    blocks: list[Block] = [
        Heading(f"{sc.name} (§{sc.section}, {res.figures_of_paper}): {sc.title}", 3)
    ]
    model = res.metrics.get("model")
    if model:
        blocks.append(
            Paragraph(
                f"Model `{model['name']}` (model file sha256 "
                f"{(model['source_sha256'] or '?')[:12]}): "
                f"scheme {model['scheme']}, order {model['order']}, castor offset "
                f"{model['castor_offset']}, disturbance {model['disturbance']}."
            )
        )
    for name, run in res.runs.items():
        if run.stop:
            blocks.append(
                Paragraph(
                    f"**{name} stopped at t = {run.stop.time:.3f} s: {run.stop.reason}** "
                    "(metrics over the logged part)."
                )
            )
    rows = []
    for row in res.metrics["metrics"]:
        rows.append(
            (
                str(row["follower"]),
                row["controller"],
                f"{row['rms_l']:.2e}",
                f"{row['rms_psi']:.2e}",
                f"{row['peak_l']:.2e}",
                f"{row['peak_psi']:.2e}",
                f"{row['rms_u']:.2f}",
                f"{row['chatter_beta']:.3g}",
                f"{row['d_ratio_1']:.2f} / {row['d_ratio_2']:.2f}",
            )
        )
    blocks.append(
        Paragraph(
            "Errors over the second half; RMS of the input norm ||u|| = sqrt(alpha^2 + "
            "beta^2) over the whole run (alpha in m/s^2, beta in rad/s^2); chattering = the "
            "total variation of beta per second. " + D_RATIO_TEXT
        )
    )
    blocks.append(
        Table(
            (
                "follower",
                "controller",
                f"{METRIC_LABELS['rms_l']} [m]",
                f"{METRIC_LABELS['rms_psi']} [rad]",
                f"{METRIC_LABELS['peak_l']} [m]",
                f"{METRIC_LABELS['peak_psi']} [rad]",
                "RMS ||u|| [m/s^2, rad/s^2]",
                "chattering beta [rad/s^3]",
                "d ratio 1 / 2 [-]",
            ),
            tuple(rows),
        )
    )
    claim_rows = []
    for c in res.claims:
        ra_l, smc_l = c.rms_l.get("ra-smc"), c.rms_l.get("smc")
        ra_p, smc_p = c.rms_psi.get("ra-smc"), c.rms_psi.get("smc")
        fac_l = f"{smc_l / ra_l:.1f}x" if ra_l and smc_l else "-"
        fac_p = f"{smc_p / ra_p:.1f}x" if ra_p and smc_p else "-"
        tracks = (
            " / ".join("yes" if x < TRACKS_BELOW else "**no**" for x in c.d_ratio)
            if c.d_ratio
            else "-"
        )
        claim_rows.append(
            (
                str(c.follower),
                f"{_yes(c.beats_l)} ({fac_l})",
                f"{_yes(c.beats_psi)} ({fac_p})",
                tracks,
                _yes(c.reached),
            )
        )
    blocks.append(
        Table(
            (
                "follower",
                "R-A SMC beats SMC in l (ratio of RMS e_l, SMC / R-A)",
                "... in psi (ratio of RMS e_psi)",
                f"d_hat tracks d: d ratio < {TRACKS_BELOW} (1 / 2)",
                f"formation reached ({METRIC_LABELS['peak_l']} < {REACHED_L} m, "
                f"{METRIC_LABELS['peak_psi']} < {REACHED_PSI} rad)",
            ),
            tuple(claim_rows),
        )
    )
    styles = describe_styles(list(res.runs))
    for key, caption in _FIGURES:
        path = res.out / f"{sc.name}_{key}.png"
        if path.exists():
            blocks.append(Image(path, f"{sc.name}: {caption.replace('{styles}', styles)}"))
    shown = res.runs.get("ra-smc") or next(iter(res.runs.values()), None)
    if shown is not None and shown.log.n_samples > 1:
        from runtime.results.animation import animation_frames

        videos = [res.out / f"{sc.name}_animation{ext}" for ext in (".mp4", ".gif")]
        video = next((v for v in videos if v.exists()), None)
        blocks.append(
            Animation(
                animation_frames(shown.log),
                f"{sc.name}: the formation moving under {shown.controller} (robots with "
                "headings, dashed links to each follower's leader, trails)",
                video,
            )
        )
    return blocks


def _differences(audit: dict, results: list[ScenarioResult]) -> list[str]:
    out: list[str] = []
    bad_states = [s for s in audit["initial_states"] if "castor" not in s["matches"]]
    if bad_states:
        names = ", ".join(f"{s['scenario']} follower {s['follower']}" for s in bad_states)
        out.append(
            "Printed initial states: none of the printed x^0 is what eq. (4)-(6) give with the "
            f"castor offset r ({names}); some match centre-to-centre distances or the "
            "quadrant-blind arctan of eq. (6). Our runs start from the printed poses, so our "
            "initial l, psi are the recomputed ones."
        )
    for res in results:
        for c in res.claims:
            where = f"{res.scenario.name}, follower {c.follower}"
            if c.beats_l is False or c.beats_psi is False:
                which = " and ".join(
                    n for n, b in (("l", c.beats_l), ("psi", c.beats_psi)) if b is False
                )
                out.append(
                    f"{where}: R-A SMC does **not** beat SMC in {which} (second-half RMS: "
                    f"l {c.rms_l.get('ra-smc', float('nan')):.2e} vs "
                    f"{c.rms_l.get('smc', float('nan')):.2e} m, psi "
                    f"{c.rms_psi.get('ra-smc', float('nan')):.2e} vs "
                    f"{c.rms_psi.get('smc', float('nan')):.2e} rad); the paper's gains are "
                    "used unchanged."
                )
            if c.reached is False:
                out.append(
                    f"{where}: the formation is not held within {REACHED_L} m / {REACHED_PSI} "
                    "rad over the second half under R-A SMC."
                )

    def ratio_range(controller: str) -> tuple[float, float, int, int] | None:
        vals = [
            x
            for res in results
            for row in res.metrics["metrics"]
            if row["controller"] == controller
            for x in (row["d_ratio_1"], row["d_ratio_2"])
        ]
        if not vals:
            return None
        return min(vals), max(vals), sum(v >= TRACKS_BELOW for v in vals), len(vals)

    ra, sat = ratio_range("ra-smc"), ratio_range("ra-smc-sat")
    if ra:
        text = (
            f"Fig. 9 claims the fuzzy outputs track d. With the paper's sign law (ra-smc), "
            f"RMS(d_hat - d)/RMS(d) over the second half ranges {ra[0]:.2f}-{ra[1]:.2f} "
            f"({ra[2]} of {ra[3]} components at or above {TRACKS_BELOW}): d_hat follows the "
            "slow part of d, not the fast part. That part is the switching of eq. (20) fed "
            "back through d itself: d of eq. (8) contains G Delta_k u_k and "
            "L (I + Delta_i) u_i, which chatter with u, while the FIS sees only "
            "(l, psi, dl, dpsi)."
        )
        if sat:
            text += (
                f" With the boundary layer (ra-smc-sat) u is smooth and the ratio drops to "
                f"{sat[0]:.2f}-{sat[1]:.2f} ({sat[2]} of {sat[3]} components at or above "
                f"{TRACKS_BELOW}; the worst where psi^d = pi puts the FIS input on the wrap "
                "of psi)."
            )
        out.append(text)
    out += [
        "The paper cites a kinematic sliding-mode tracker for the leader [30] without giving "
        "it; ours is documented in runtime/control/leader.py. The robots start at rest; the paper "
        "gives neither initial velocities nor Theta(0) (we use 0).",
        "Chattering (Fig. 7): the sign term of eq. (20) passes through G^{-1}, whose entries "
        "grow like l/r, so beta switches by tens of rad/s^2 at 1 kHz; ra-smc-sat (the "
        "boundary layer the paper suggests) removes most of it at a small cost in accuracy.",
        "Eq. (21) is implemented as printed, dTheta/dt = Gamma^{-1} s xi with Gamma = 5e-5, "
        "i.e. an adaptation gain of 2e4.",
    ]
    return out


#: Folder (in the output folder) of the long-horizon section's metrics.json and figures.
LONG_HORIZON_DIR = "long-horizon"


def _rms_pair(values: list[float]) -> str:
    return " / ".join(f"{v:.2e}" for v in values) if values else "-"


def _long_horizon_blocks(long_runs: dict, out: Path) -> list[Block]:
    """Section 4: the runs of :func:`runtime.report.long_horizon.run_long_horizon`."""
    from runtime.report.long_horizon import (
        DURATION,
        EARLY_WINDOW,
        LAST_WINDOW,
        LOG_EVERY,
        REMEDIES,
        SPEED_LIMIT,
        WINDOW,
    )

    blocks: list[Block] = [
        Heading("6. The long horizon"),
        Paragraph(
            f"The paper simulates 20 s; robots run for hours. Each scenario for {DURATION:g} s "
            f"on the C backend (a sample every {LOG_EVERY} periods; the stop checks see every "
            f"period; speed limit {SPEED_LIMIT:g} m/s), with the paper's settings and with "
            "each remedy: "
            + "; ".join(f"{r.name}: {r.what}" for r in REMEDIES)
            + ". Eq. (3) leaves the lateral velocity v_perp = -xdot sin(theta) + ydot "
            "cos(theta) an undamped integrator of the disturbance pi (derive/lateral_slip.py), "
            f"so it wanders. RMS per follower (follower order), over the last {LAST_WINDOW:g} s "
            f"of the logged part and over {EARLY_WINDOW[0]:g}-{EARLY_WINDOW[1]:g} s; the "
            f"figures show the RMS over consecutive {WINDOW:g} s windows, ||Theta_q|| and v_perp; "
            "the last column is the largest ||Theta_q|| of the last sample (0 for the sole SMC), "
            "which shows a drift of eq. (21) that lateral damping does not remove."
        ),
    ]
    rows = []
    for name, by in long_runs.items():
        for remedy, runs in by.items():
            for v, r in runs.items():
                end = (
                    "completed"
                    if r["completed"]
                    else f"**stopped at {r['stop']['time']:.1f} s**: {r['stop']['reason']}"
                )
                rows.append(
                    (
                        name,
                        remedy,
                        v,
                        end,
                        _rms_pair(r["rms_l_last"]),
                        _rms_pair(r["rms_l_early"]),
                        _rms_pair(r["rms_psi_last"]),
                        _rms_pair(r["rms_psi_early"]),
                        f"{max(r['peak_v_perp']):.3g}" if r["peak_v_perp"] else "-",
                        f"{max(max(p) for p in r['final_theta_norm']):.3g}"
                        if r["final_theta_norm"]
                        else "-",
                    )
                )
    blocks.append(
        Table(
            (
                "scenario",
                "model",
                "controller",
                "end",
                "RMS e_l last [m]",
                f"RMS e_l {EARLY_WINDOW[0]:g}-{EARLY_WINDOW[1]:g} s [m]",
                "RMS e_psi last [rad]",
                f"RMS e_psi {EARLY_WINDOW[0]:g}-{EARLY_WINDOW[1]:g} s [rad]",
                "peak |v_perp| [m/s]",
                "last max ||Theta_q||",
            ),
            tuple(rows),
        )
    )
    for name in long_runs:
        path = out / LONG_HORIZON_DIR / f"{name}_long_horizon.png"
        if path.exists():
            blocks.append(
                Image(
                    path,
                    f"{name} over {DURATION:g} s: windowed RMS, "
                    "||Theta||, v_perp; a column per model",
                )
            )
    return blocks


def build_report(
    audit: dict,
    results: list[ScenarioResult],
    out: Path,
    *,
    long_horizon: dict | None = None,
    sections: Sequence[Sequence[Block]] = (),
) -> list[Path]:
    """Write ``out/report.md`` and ``out/report.html``; return their paths. ``sections``
    (each a list of blocks, starting with its :class:`~runtime.base.markup.Heading`) follow
    section 3; with ``long_horizon`` (the result of
    :func:`runtime.report.long_horizon.run_long_horizon`) the report ends with the long horizon."""
    blocks: list[Block] = [
        Heading("formation-smc: reproducing Qian, Tong, Xu", 1),
        Paragraph(
            "Robust multi-robot formations via a sliding mode controller and fuzzy compensator: "
            "the paper's model re-derived and audited, and its four simulation scenarios (§4) "
            f"run with every controller ({', '.join(VARIANTS)}) at the paper's gains. "
            "Errors are the formation error e = [l - l^d, wrap(psi - psi^d)]; RMS over the "
            "second half of each run."
        ),
    ]
    blocks += _audit_blocks(audit)
    blocks.append(Heading("2. The scenarios of §4"))
    summary = []
    for res in results:
        beats = [c.beats_l and c.beats_psi for c in res.claims]
        summary.append(
            (
                res.scenario.name,
                res.figures_of_paper,
                f"{sum(bool(b) for b in beats)} of {len(beats)}",
                f"{sum(bool(c.reached) for c in res.claims)} of {len(res.claims)}",
                f"{res.scenario.duration:g} s at {1 / res.scenario.dt:g} Hz",
            )
        )
    blocks.append(
        Table(
            (
                "scenario",
                "paper",
                "followers where R-A SMC beats SMC in l and psi",
                "formation reached (R-A SMC)",
                "horizon",
            ),
            tuple(summary),
        )
    )
    for res in results:
        blocks += _scenario_blocks(res)
    blocks += [
        Heading("3. Where our results differ from the paper, and why"),
        Bullets(tuple(_differences(audit, results))),
    ]
    for extension in EXTENSIONS:  # runtime.report.reproduce.EXTENSIONS: from the paper's runs
        blocks += extension(results, out)
    for section in sections:  # runtime.report.reproduce.REPORT_SECTIONS: runs of their own
        blocks += list(section)
    if long_horizon is not None:
        blocks += _long_horizon_blocks(long_horizon, out)
    md, page = out / "report.md", out / "report.html"
    md.write_text(to_markdown(blocks, out), encoding="utf-8")
    page.write_text(to_html(blocks, "formation-smc: reproduction report"), encoding="utf-8")
    return [md, page]

"""The tables of docs/truncation.md: the truncated compensator (``[fuzzy] truncate``).

- ``--window``: the worst dropped mass ``sup r`` of one input at the paper's widths for
  each number of kept levels, the kept mass's worst deficit ``1 - prod (1 - sup r)`` over
  the four inputs and the a-priori bound's factor on ``||Theta_q||_inf``
  (:mod:`runtime.control.truncation`).
- ``--measured``: the paper's four scenarios (20 s, ra-smc, their own Delta draw) with
  each truncation level, replayed period by period: the largest ``|d_hat - d_hat'|`` of
  the full rule base on the run's ``Theta_n`` against the truncated estimate, the largest
  per-period bound, the largest ratio of the two, and the largest ``|d_hat'|``.
- ``--cost``: instructions per ``fsmc_step`` (QEMU ``-icount``, median and maximum over
  400 periods of line-circle, float) on each board for each rule base
  (:mod:`runtime.pil.cost`), and the ratio to the full rule base's median.
- ``--campaign``: ``formation campaign`` (runtime/campaigns/truncation.toml, one file per
  scenario and rule base, the same seed: the same Delta draws for every rule base) of the
  four scenarios, 100 draws each, R-A SMC with each rule base and SMC: per scenario and
  rule base the mean over the draws of the worst follower's second-half RMS ``e_l`` and
  ``e_psi`` (and their ratio to the full rule base's), the largest ``|alpha|`` and
  ``|beta|``, and the share of draws where R-A SMC's RMS is below SMC's on the same draw.

The rule bases: the paper's 625 rules (``full``), ``truncate = 4, 3, 2, 1`` (256, 81, 16,
1 rules a step), and a base of 3 levels designed as such (centres ``-pi/2, 0, pi/2``,
widths ``sqrt(2) pi / 4``: the paper's ratio of spacing to width), full (81 rules) and
with ``truncate = 2`` (16).

Run: ``.venv/bin/python tests/benchmarks/truncation_tables.py --window`` (``--measured``,
``--cost``, ``--campaign [--draws N] [--workers N]``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from runtime.control import truncation  # noqa: E402
from runtime.control.fuzzy import FuzzyConfig, basis_parts_function  # noqa: E402
from runtime.report.reproduce import PAPER_SCENARIOS  # noqa: E402
from runtime.scenario.spec import Scenario, load_scenario  # noqa: E402

CAMPAIGN = REPO / "runtime" / "campaigns" / "truncation.toml"
DESIGNED_WIDTH = math.sqrt(2.0) * math.pi / 4.0
#: name -> (the [fuzzy] keys of the campaign's [set] as TOML lines, the FuzzyConfig)
BASES: dict[str, tuple[list[str], FuzzyConfig]] = {
    "full": ([], FuzzyConfig()),
    **{
        f"truncate {k}": ([f'"fuzzy.truncate" = {k}'], FuzzyConfig(truncate=k))
        for k in (4, 3, 2, 1)
    },
}
_DESIGNED = [
    '"fuzzy.centres" = [{ pi = -0.5 }, 0.0, { pi = 0.5 }]',
    f'"fuzzy.widths" = {DESIGNED_WIDTH!r}',
]
for _k in (None, 2):
    _centres = ((-math.pi / 2, 0.0, math.pi / 2),) * 4
    _cfg = FuzzyConfig(centres=_centres, widths=((DESIGNED_WIDTH,) * 3,) * 4, truncate=_k)
    _lines = _DESIGNED + ([f'"fuzzy.truncate" = {_k}'] if _k else [])
    BASES["3 levels" + (f", truncate {_k}" if _k else "")] = (_lines, _cfg)


def with_base(sc: Scenario, cfg: FuzzyConfig) -> Scenario:
    fz = dataclasses.replace(cfg, psi_input=sc.fuzzy.psi_input)
    return dataclasses.replace(sc, fuzzy=fz)


# --------------------------------------------------------------------------- window


def window_markdown() -> str:
    lines = [
        "| levels kept per input | rules a step | sup r (one input) | "
        "1 - prod (1 - sup r) | bound on abs(d_hat - d_hat') / norm(Theta_q, inf) |",
        "|---|---|---|---|---|",
    ]
    for k in (4, 3, 2, 1):
        cfg = FuzzyConfig(truncate=k)
        r = truncation.worst_dropped_mass(cfg, 0)
        f = truncation.a_priori_factor(cfg)
        lines.append(f"| {k} | {k**4} | {r:.4f} | {f:.4f} | {2 * f:.4f} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------- measured


def replay_gaps(sc: Scenario, log, funcs) -> tuple[float, float, float, float, float]:
    """(max gap, max bound, max gap / bound, max |d_hat'|, max |replayed - logged|)."""
    fz, full = sc.fuzzy, FuzzyConfig(psi_input=sc.fuzzy.psi_input)
    n = log.t.size
    T = sc.controller_period
    gamma = np.asarray(sc.controller.gamma)
    rel_map = funcs.relative_state.map(n)
    trunc_parts = basis_parts_function(fz).map(n)
    full_parts = basis_parts_function(full).map(n)
    worst = [0.0, 0.0, 0.0, 0.0, 0.0]
    for f in range(log.l.shape[1]):
        i, kf = int(log.leader_index[f]), f + 1
        rel = rel_map(log.q[:, i].T, log.dq[:, i].T, log.q[:, kf].T, log.dq[:, kf].T, sc.radius)
        rel = np.vstack([np.asarray(v) for v in rel[:4]])  # (4, n)
        psi_d = float(log.desired[f, 1])
        if fz.psi_input == "continuous":
            rel[1] = rel[1] - 2 * np.pi * np.ceil((rel[1] - psi_d - np.pi) / (2 * np.pi))
        xi_t = _xi(trunc_parts(rel))
        xi_f = _xi(full_parts(rel))
        s = log.s[:, f]
        theta = np.zeros((fz.n_rules, 2))
        for m in range(n):
            dh_t = theta.T @ xi_t[m]
            gap = np.abs(theta.T @ xi_f[m] - dh_t)
            bound = truncation.estimate_bound(fz, rel[:, m], theta)
            worst[0] = max(worst[0], float(np.max(gap)))
            worst[1] = max(worst[1], float(np.max(bound)))
            if np.max(bound) > 0:
                worst[2] = max(worst[2], float(np.max(gap / np.maximum(bound, 1e-300))))
            worst[3] = max(worst[3], float(np.max(np.abs(dh_t))))
            worst[4] = max(worst[4], float(np.max(np.abs(dh_t - log.d_hat[m, f]))))
            theta = theta + np.outer(xi_t[m], T * s[m] / gamma)
    return tuple(worst)  # type: ignore[return-value]


def _xi(parts) -> np.ndarray:
    head, last = (np.asarray(v) for v in parts)  # (H, n), (K, n)
    return (head.T[:, :, None] * last.T[:, None, :]).reshape(head.shape[1], -1)


def measured_markdown() -> str:
    from runtime.model.functions import load_model_functions
    from runtime.sim.simulate import simulate

    lines = [
        "| scenario | levels kept | max abs(d_hat - d_hat') | max bound | max gap / bound "
        "| max abs(d_hat') |",
        "|---|---|---|---|---|---|",
    ]
    for name, _fig in PAPER_SCENARIOS:
        base = load_scenario(name)
        funcs = load_model_functions(base.model)
        for k in (4, 3, 2, 1):
            sc = with_base(base, FuzzyConfig(truncate=k))
            run = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
            gap, bound, ratio, dmax, replay = replay_gaps(sc, run.log, funcs)
            if replay > 1e-6 * max(dmax, 1.0):
                raise SystemExit(f"{name}, truncate {k}: the replay is not the run ({replay})")
            lines.append(f"| {name} | {k} | {gap:.3g} | {bound:.3g} | {ratio:.3f} | {dmax:.3g} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------- cost


def cost_rows(
    boards: list[str] | None = None, periods: int = 400
) -> list[tuple[str, str, int, float, float]]:
    from runtime.model.functions import load_model_functions
    from runtime.pil.cost import step_cost
    from runtime.pil.machines import MACHINES
    from runtime.sim.simulate import with_overrides

    base = load_scenario("line-circle")
    funcs = load_model_functions(base.model)
    rows = []
    for board in boards or list(MACHINES):
        for name, (_lines, cfg) in BASES.items():
            sc = with_overrides(with_base(base, cfg), duration=periods * 1e-3)
            c, _cal = step_cost(
                sc, funcs, "ra-smc", periods=periods, bench_steps=20, target=board,
                real="float",
            )  # fmt: skip
            rows.append((board, name, cfg.n_active, c.median_closed_loop, c.max_closed_loop))
    return rows


def cost_markdown(rows: list[tuple[str, str, int, float, float]]) -> str:
    from runtime.pil.machines import MACHINES

    lines = [
        "| board | clock [MHz] | rule base | rules a step | insns/step median | max "
        "| full / this | us/step at the clock | share of 1 ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    full = {b: med for b, name, _n, med, _mx in rows if name == "full"}
    for board, name, n, med, mx in rows:
        mhz = MACHINES[board].clock_mhz
        us = mx / mhz
        lines.append(
            f"| {board} | {mhz} | {name} | {n} | {med:.0f} | {mx:.0f} | {full[board] / med:.2f} "
            f"| {us:.1f} | {us / 10:.1f} % |"
        )
    return "\n".join(lines)


# --------------------------------------------------------------------------- campaign


def campaign_text(scenario: str, base: str, draws: int) -> str:
    """runtime/campaigns/truncation.toml for ``scenario`` and rule base ``base``."""
    text = CAMPAIGN.read_text(encoding="utf-8")
    head, _sep, _set = text.partition("[set]")
    head = head.replace('scenario = "line-circle"', f'scenario = "{scenario}"')
    head = head.replace('name = "truncation"', f'name = "{_slug(scenario, base)}"')
    head = head.replace("draws = 100", f"draws = {draws}")
    lines = BASES[base][0]
    return head + ("[set]\n" + "\n".join(lines) + "\n" if lines else "")


def _slug(scenario: str, base: str) -> str:
    return f"truncation-{scenario}-" + base.replace(", ", "-").replace(" ", "")


def run_campaigns(out: Path, draws: int, workers: int) -> dict[tuple[str, str], list[dict]]:
    """Every scenario and rule base's campaign, one after the other on one local Dask
    cluster of ``workers`` (niced), as ``formation campaign FILE --out DIR`` runs it."""
    import pyarrow.parquet as pq

    from runtime.campaign.cluster import connect
    from runtime.campaign.execute import run_campaign
    from runtime.campaign.spec import load_campaign

    os.nice(10)  # the workers inherit it
    rows: dict[tuple[str, str], list[dict]] = {}
    with connect(workers) as client:
        for scenario, _fig in PAPER_SCENARIOS:
            for base in BASES:
                path = out / f"{_slug(scenario, base)}.toml"
                path.write_text(campaign_text(scenario, base, draws), encoding="utf-8")
                dest = out / _slug(scenario, base)
                run_campaign(load_campaign(path), dest, client=client, progress=False, force=True)
                rows[(scenario, base)] = pq.read_table(dest / "runs.parquet").to_pylist()
    return rows


def campaign_markdown(rows: dict[tuple[str, str], list[dict]]) -> str:
    lines = [
        "| scenario | rule base | rules a step | R-A SMC completed | RMS e_l [m] | / full "
        "| RMS e_psi [rad] | / full | max abs(alpha) | max abs(beta) "
        "| R-A SMC below SMC: e_l | e_psi |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scenario in dict.fromkeys(sc for sc, _base in rows):
        full = _means(rows[(scenario, "full")])
        for base, (_lines, cfg) in BASES.items():
            ra = _by_draw(rows[(scenario, base)], "ra-smc")
            smc = _by_draw(rows[(scenario, base)], "smc")
            draws = sorted(ra)
            done = sum(_ok(ra[d]) for d in draws)
            wins = [
                np.mean([_lower(ra[d], smc.get(d), key) for d in draws])
                for key in ("rms_l", "rms_psi")
            ]
            share = f"{100 * wins[0]:.0f} % | {100 * wins[1]:.0f} %"
            if done < len(draws):  # the RMS of a run that stopped is not comparable
                lines.append(
                    f"| {scenario} | {base} | {cfg.n_active} | {done} of {len(draws)} "
                    f"| - | - | - | - | - | - | {share} |"
                )
                continue
            m = _means(rows[(scenario, base)])
            alpha = max(float(ra[d]["peak_alpha"]) for d in draws)
            beta = max(float(ra[d]["peak_beta"]) for d in draws)
            lines.append(
                f"| {scenario} | {base} | {cfg.n_active} | {done} of {len(draws)} "
                f"| {m[0]:.3g} | {m[0] / full[0]:.3f} | {m[1]:.3g} | {m[1] / full[1]:.3f} "
                f"| {alpha:.3g} | {beta:.3g} | {share} |"
            )
    return "\n".join(lines)


def _by_draw(rows: list[dict], controller: str) -> dict[int, dict]:
    return {int(r["draw"]): r for r in rows if r["controller"] == controller}


def _ok(row: dict | None) -> bool:
    return bool(row) and bool(row.get("completed")) and not row.get("error")


def _lower(ra: dict, smc: dict | None, key: str) -> float:
    """1 when R-A SMC's metric is below SMC's on the draw (a run that did not complete
    loses; a tie counts one half)."""
    if not _ok(ra):
        return 0.0
    if not _ok(smc):
        return 1.0
    assert smc is not None
    a, b = float(ra[key]), float(smc[key])
    return 1.0 if a < b else (0.5 if a == b else 0.0)


def _means(rows: list[dict]) -> tuple[float, float]:
    """R-A SMC's mean over the draws of the worst follower's RMS e_l and e_psi."""
    ra = [r for r in rows if r["controller"] == "ra-smc"]
    if not all(_ok(r) for r in ra):
        raise SystemExit(f"R-A SMC did not complete draws {[r['draw'] for r in ra if not _ok(r)]}")
    return (
        float(np.mean([r["rms_l"] for r in ra])),
        float(np.mean([r["rms_psi"] for r in ra])),
    )


def read_campaigns(out: Path) -> dict[tuple[str, str], list[dict]]:
    """The rows of campaigns run before into ``out`` (``--from``): the scenarios whose
    campaigns of every rule base are there, in the paper's order."""
    import pyarrow.parquet as pq

    found = {}
    for scenario, _fig in PAPER_SCENARIOS:
        paths = {b: out / _slug(scenario, b) / "runs.parquet" for b in BASES}
        if all(p.is_file() for p in paths.values()):
            for base, path in paths.items():
                found[(scenario, base)] = pq.read_table(path).to_pylist()
    return found


def cli() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    for flag in ("window", "measured", "cost", "campaign"):
        g.add_argument(f"--{flag}", action="store_true")
    p.add_argument("--draws", type=int, default=100, help="draws per campaign (--campaign)")
    p.add_argument("--boards", help="comma-separated boards (--cost; default: all six)")
    p.add_argument("--periods", type=int, default=400, help="closed-loop periods (--cost)")
    p.add_argument("--workers", type=int, default=2, help="local Dask workers (--campaign)")
    p.add_argument("--out", type=Path, help="keep the campaigns' folders here (--campaign)")
    p.add_argument("--from", dest="source", type=Path, help="read the campaigns of --out DIR")
    args = p.parse_args()
    if args.window:
        print(window_markdown())
    elif args.measured:
        print(measured_markdown())
    elif args.cost:
        boards = args.boards.split(",") if args.boards else None
        print(cost_markdown(cost_rows(boards, args.periods)))
    elif args.source is not None:
        print(campaign_markdown(read_campaigns(args.source)))
    elif args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        print(campaign_markdown(run_campaigns(args.out, args.draws, args.workers)))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            print(campaign_markdown(run_campaigns(Path(tmp), args.draws, args.workers)))


if __name__ == "__main__":
    cli()

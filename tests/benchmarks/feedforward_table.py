"""The comparison of docs/feedforward.md: ``ra-smc``, ``ra-smc-ff`` and ``smc`` follower by
follower, as ``formation simulate <scenario> --backend c`` computes them.

For each of the paper's four scenarios (§4, 20 s, as shipped: ``psi_input =
"continuous"``, the link carries the leader's input of the previous period), one Markdown
row per follower: the second-half RMS of ``e_l`` [m] and of ``e_psi`` [rad] of the three
controllers, and ``d_ratio`` (``RMS(d_hat - d) / RMS(d)``, components 1 / 2) of the two
adaptive ones. ``--delay S`` gives every follower's link that delay (the leader's state
and input arrive ``S`` late); ``--scenario NAME`` runs that scenario alone.

Run: ``.venv/bin/python tests/benchmarks/feedforward_table.py [--delay 0.02]``.
"""

from __future__ import annotations

import argparse
import dataclasses

from runtime.results.metrics import metrics_table
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate

SCENARIOS = ("line-circle", "triangle-circle", "line-sine", "pentagon-line")
COMPARED = ("ra-smc", "ra-smc-ff", "smc")


def _delayed(scenario, delay: float):
    followers = tuple(
        dataclasses.replace(f, communication=dataclasses.replace(f.communication, delay=delay))
        for f in scenario.followers
    )
    return dataclasses.replace(scenario, followers=followers)


def rows(name: str, delay: float) -> list[str]:
    sc = load_scenario(name)
    if delay:
        sc = _delayed(sc, delay)
    runs = {c: simulate(sc, c, progress=False, backend="c") for c in COMPARED}
    stops = [f"{c} stops at {r.stop.time:.3f} s" for c, r in runs.items() if r.stop]
    table = metrics_table({c: r.log for c, r in runs.items()})
    by = {(m["controller"], m["follower"]): m for m in table}
    out = []
    for f in sorted({m["follower"] for m in table}):
        cells = [name, str(f)]
        cells += [f"{by[(c, f)]['rms_l']:.2e}" for c in COMPARED]
        cells += [f"{by[(c, f)]['rms_psi']:.2e}" for c in COMPARED]
        cells += [
            f"{by[(c, f)]['d_ratio_1']:.2f} / {by[(c, f)]['d_ratio_2']:.2f}" for c in COMPARED[:2]
        ]
        out.append("| " + " | ".join(cells) + " |")
    return out + [f"<!-- {s} -->" for s in stops]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--delay", type=float, default=0.0)
    parser.add_argument("--scenario", action="append")
    args = parser.parse_args()
    if args.delay:
        print(f"delay {args.delay:g} s on every follower's link")
    print(
        "| scenario | follower | RMS e_l ra-smc | ra-smc-ff | smc | RMS e_psi ra-smc | "
        "ra-smc-ff | smc | d ratio 1 / 2 ra-smc | ra-smc-ff |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.scenario or SCENARIOS:
        for line in rows(name, args.delay):
            print(line, flush=True)


if __name__ == "__main__":
    main()

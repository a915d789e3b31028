"""``formation simulate``: one scenario, one or all controllers; logs, metrics, figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from runtime.model_functions import load_model_functions
from runtime.results import write_results
from runtime.scenario import load_scenario
from runtime.simulate import BACKENDS, simulate, with_overrides
from runtime.sliding_mode import VARIANTS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO|PATH",
                   help="scenario name in runtime/scenarios/ or a path to a scenario file")
    p.add_argument("--controller", default="all", choices=(*VARIANTS, "all"),
                   help="controller variant, or all of them (default: all)")
    p.add_argument("--duration", type=float, metavar="S", help="simulated time [s]")
    p.add_argument("--dt", type=float, metavar="S", help="plant integration step [s]")
    p.add_argument("--seed", type=int, metavar="N", help="seed of the Delta draws (eq. 30)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output folder (default: results/<scenario>/)")
    p.add_argument("--backend", choices=BACKENDS, default="python",
                   help="python: CasADi's virtual machine (default); c: the whole loop in C, "
                   "compiled on first use into a cache")
    p.add_argument("--log-every", type=int, default=1, metavar="K",
                   help="keep every K-th controller period in the log (default: 1, all)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")


def run(args: argparse.Namespace) -> int:
    scenario = with_overrides(
        load_scenario(args.scenario), duration=args.duration, dt=args.dt, seed=args.seed
    )
    funcs = load_model_functions(scenario.model)
    variants = VARIANTS if args.controller == "all" else (args.controller,)
    runs = {}
    for v in variants:
        runs[v] = simulate(scenario, v, funcs, progress=not args.json, backend=args.backend,
                           log_every=args.log_every)
        if runs[v].interrupted:  # Ctrl-C: write what ran, then stop
            break
    out = args.out or Path("results") / scenario.name
    metrics = write_results(runs, out, figures_too=not args.no_figures)
    if args.json:
        print(json.dumps(metrics, indent=2, sort_keys=True))
    else:
        for row in metrics["metrics"]:
            print(
                f"{row['controller']:<11} follower {row['follower']}: "
                f"RMS e_l {row['rms_l']:.3e} m, RMS e_psi {row['rms_psi']:.3e} rad "
                f"(second half), peak e_l {row['peak_l_all']:.3f} m"
            )
        print(f"results in {out}/")
    stopped = [(v, r.stop) for v, r in runs.items() if r.stop]
    for v, stop in stopped:
        print(f"formation simulate: {v} stopped at t = {stop.time:.3f} s: {stop.reason}; "
              f"log kept up to there in {out}/", file=sys.stderr)
    if any(r.interrupted for r in runs.values()):
        print("formation simulate: interrupted", file=sys.stderr)
        return 130
    return 1 if stopped else 0




"""Long-horizon stop times under the paper's model, over seeds (docs/adaptation.md).

Under the shipped model ``paper`` a follower of line-circle reaches ``l <= r`` (Remark 4)
after some hundreds of seconds, whichever adaptation law; the time of that stop is
chaotic (a run again with another draw of ``Delta``, eq. 30, moves it by hundreds of
seconds), so it is reported over draws: for each law, the median, the smallest and the
largest stop time of R-A SMC over ``--seeds`` draws (seeds 1..N of ``[delta]``), each run
3600 s on the C backend, logged every 10 periods. A run that completes the hour counts
as 3600 s and is named.

Run: ``.venv/bin/python tests/benchmarks/stop_times.py [--seeds 10]`` (about 10 s a run
on one core, 30 runs).
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate, with_overrides

#: (label, ControllerConfig changes) of the laws of docs/adaptation.md's table
LAWS = (
    ("paper", {}),
    ("sigma = 0.1", {"adaptation": "sigma", "sigma": 0.1}),
    ("projection bound = 50", {"adaptation": "projection", "bound": 50.0}),
)
HOUR = 3600.0


def stop_time(law: dict, seed: int) -> float:
    sc = with_overrides(load_scenario("line-circle"), duration=HOUR, seed=seed)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, **law))
    run = simulate(sc, "ra-smc", progress=False, backend="c", log_every=10)
    return float(run.stop.time) if run.stop else HOUR


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--law", action="append", help="run this law alone (a label above)")
    parser.add_argument("--verbose", action="store_true", help="print each run as it ends")
    args = parser.parse_args()
    for label, law in LAWS:
        if args.law and label not in args.law:
            continue
        times: list[float] = []
        for seed in range(1, args.seeds + 1):
            times.append(stop_time(law, seed))
            if args.verbose:
                print(f"# {label}, seed {seed}: {times[-1]:.1f} s", flush=True)
        arr = np.array(times)
        done = int(np.sum(arr >= HOUR))
        print(
            f"{label}: stop time over {args.seeds} seeds: median {np.median(arr):.1f} s, "
            f"range {arr.min():.1f} to {arr.max():.1f} s ({done} completed the hour); "
            f"all: {' '.join(f'{t:.1f}' for t in times)}",
            flush=True,
        )


if __name__ == "__main__":
    main()

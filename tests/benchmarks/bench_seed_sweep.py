"""A seed sweep on the C backend: one library for every draw.

20 runs of ``line-circle`` (ra-smc, 20 s) from the Python API with the seeds 0..19
(each seed draws other Delta, eq. 30), against 20 runs of one seed; each sweep starts
from an empty cache and nothing loaded, so each compiles its library once. Target of
the issue: the seed sweep costs at most 1.2x the one-seed sweep and leaves exactly one
cache entry (every value of a run is a run-time parameter of the library). Best of
:data:`REPEAT`.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

from runtime.model.functions import load_model_functions
from runtime.scenario.spec import load_scenario
from runtime.sim import csim
from runtime.sim.simulate import simulate, with_overrides

RUNS = 20
REPEAT = 3


def _sweep(seeds: list[int]) -> tuple[float, int]:
    """Wall seconds of one run per seed from an empty cache, and the entries it left."""
    funcs = load_model_functions("paper")
    sc = load_scenario("line-circle")
    saved = os.environ.get("FORMATION_CACHE")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FORMATION_CACHE"] = tmp
        csim._loaded.clear()
        try:
            start = time.perf_counter()
            for seed in seeds:
                run = simulate(with_overrides(sc, seed=seed), "ra-smc", funcs, progress=False,
                               backend="c")  # fmt: skip
                assert run.completed
            seconds = time.perf_counter() - start
            entries = sum(1 for p in Path(tmp).iterdir() if not p.name.startswith("."))
        finally:
            csim._loaded.clear()
            if saved is None:
                os.environ.pop("FORMATION_CACHE", None)
            else:
                os.environ["FORMATION_CACHE"] = saved
    return seconds, entries


def main() -> dict:
    one, many, entries = [], [], set()
    for _ in range(REPEAT):
        s, _ = _sweep([1] * RUNS)
        one.append(s)
        s, n = _sweep(list(range(RUNS)))
        many.append(s)
        entries.add(n)
    ratio = min(many) / min(one)
    return {
        "command": "simulate(with_overrides(load_scenario('line-circle'), seed=s), 'ra-smc', "
        "backend='c') for 20 seeds, from an empty cache",
        "one_seed_s": round(min(one), 3),
        "seeds_0_19_s": round(min(many), 3),
        "ratio": round(ratio, 3),
        "cache_entries": sorted(entries),
        "targets": {
            "ratio_at_most_1.2": {"value": round(ratio, 3), "met": ratio <= 1.2},
            "one_cache_entry": {"value": sorted(entries), "met": entries == {1}},
        },
    }


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))

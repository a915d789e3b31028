"""The adaptive laws of docs/adaptation.md on line-circle over an hour: one table row each.

Line-circle (§4.1, both followers), R-A SMC, the C backend, a log row every 10 periods;
the model ``paper`` (as shipped) or ``paper-damped`` (lateral damping), and the law of
eq. (21) as printed, the sigma-modification or the projection (:data:`LAWS`). Per row:
how the run ended, the RMS of ``e_l = l - l^d`` and ``e_psi = wrap(psi - psi^d)`` over
both followers and of ``max |d_hat|`` (a proxy for ``|Theta|``, since ``|d_hat_q| <=
|Theta_q|`` for ``|xi| <= 1``), over ``10 <= t < 20 s`` (:data:`EARLY`) and over the last
:data:`LAST` s of the run.

``--duration 20`` runs the paper's 20 s alone and prints the early window of both models
(seconds); the default runs the hour for ``paper-damped``, whose runs complete it. Under
``paper`` every law stops before the hour at a time that is chaotic
(tests/benchmarks/stop_times.py gives it over draws), so its hour is not a row here.

Run: ``.venv/bin/python tests/benchmarks/adaptation_hour.py [--duration S] [--model M]``.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from runtime.results.metrics import formation_error, rms_between
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate, with_overrides

#: (law, parameter label, ControllerConfig changes)
LAWS = (
    ("paper", "-", {}),
    ("sigma", "sigma = 0.01", {"adaptation": "sigma", "sigma": 0.01}),
    ("sigma", "sigma = 0.1", {"adaptation": "sigma", "sigma": 0.1}),
    ("sigma", "sigma = 1.0", {"adaptation": "sigma", "sigma": 1.0}),
    ("projection", "bound = 10.0", {"adaptation": "projection", "bound": 10.0}),
    ("projection", "bound = 50.0", {"adaptation": "projection", "bound": 50.0}),
    ("projection", "bound = 200.0", {"adaptation": "projection", "bound": 200.0}),
)
HOUR = 3600.0
EARLY = (10.0, 20.0)
LAST = 600.0
LOG_EVERY = 10


def row(model: str, law: dict, duration: float) -> dict:
    """The figures of one run (module docstring)."""
    sc = with_overrides(load_scenario("line-circle"), duration=duration)
    sc = dataclasses.replace(sc, model=model, controller=dataclasses.replace(sc.controller, **law))
    run = simulate(sc, "ra-smc", progress=False, backend="c", log_every=LOG_EVERY)
    log = run.log
    t = np.asarray(log.t, dtype=float)
    e = formation_error(log.l, log.psi, log.desired)
    d_hat = np.abs(np.asarray(log.d_hat, dtype=float))
    end = float(t[-1])

    def rms(j: int, a: float, b: float) -> float:
        return float(np.sqrt(np.mean(rms_between(t, e[..., j], a, b) ** 2)))

    def peak(a: float, b: float) -> float:
        return float(np.max(d_hat[(t >= a) & (t < b)]))

    last = (max(end - LAST, 0.0), end + 1.0)
    return {
        "end": f"completed {duration:g} s" if run.completed else f"stop at {run.stop.time:.1f} s",
        "early": (rms(0, *EARLY), rms(1, *EARLY), peak(*EARLY)),
        "last": (rms(0, *last), rms(1, *last), peak(*last)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=HOUR, help="simulated time [s]")
    parser.add_argument("--model", action="append", help="this model alone")
    args = parser.parse_args()
    hour = args.duration > EARLY[1]
    models = args.model or (["paper-damped"] if hour else ["paper", "paper-damped"])
    if hour:
        print(
            "| model | law | parameter | run | RMS l err last 10 min [m] "
            "| RMS psi err last 10 min [rad] | max abs d_hat last 10 min |"
        )
        print("|---|---|---|---|---|---|---|")
    else:
        print(
            "| model | law | parameter | RMS l err 10-20 s [m] | RMS psi err 10-20 s [rad] "
            "| max abs d_hat 10-20 s |"
        )
        print("|---|---|---|---|---|---|")
    for model in models:
        for name, label, law in LAWS:
            r = row(model, law, args.duration)
            figures = r["last"] if hour else r["early"]
            cells = [f"`{model}`", f"`{name}`", label] + ([r["end"]] if hour else [])
            cells += [f"{v:.3g}" for v in figures]
            print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()

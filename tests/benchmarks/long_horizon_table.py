"""The remedies of the long horizon (docs/adaptation.md): the paper's four scenarios for an
hour under lateral damping, alone and with each robust law of eq. (21).

The runs of ``formation reproduce --long-horizon`` (runtime/report/long_horizon.py: the C
backend, a sample every 100 periods, a speed limit of 20 m/s) for the remedies that damp
the lateral slip (``paper-damped``, ``damped-projection``, ``damped-sigma``) and both
controllers, without the figures. Per run: how it ended, and the worst follower's RMS of
``e_l`` and ``e_psi`` over the last 600 s divided by its RMS over 10-20 s; then the range
of those ratios over every run. The remedy ``paper`` (the model as printed) is left out:
its runs stop at chaotic times (tests/benchmarks/stop_times.py gives them over draws).

Run: ``.venv/bin/python tests/benchmarks/long_horizon_table.py`` (24 runs of an hour).
"""

from __future__ import annotations

from runtime.model.loader import load_model
from runtime.report.long_horizon import CONTROLLERS, REMEDIES, remedy_scenario, run_summary
from runtime.sim.simulate import simulate

SCENARIOS = ("line-circle", "line-sine", "pentagon-line", "triangle-circle")
LOG_EVERY = 100


def main() -> None:
    print("| scenario | remedy | controller | over 1 h | worst ratio, l | worst ratio, psi |")
    print("|---|---|---|---|---|---|")
    ratios: dict[str, list[float]] = {"l": [], "psi": []}
    for name in SCENARIOS:
        for remedy in REMEDIES:
            if remedy.model == "paper":
                continue
            sc = remedy_scenario(name, remedy)
            funcs = load_model(sc.model).model_functions
            for v in CONTROLLERS:
                run = simulate(sc, v, funcs, backend="c", log_every=LOG_EVERY, progress=False)
                s = run_summary(run)
                worst = {
                    q: max(
                        a / b for a, b in zip(s[f"rms_{q}_last"], s[f"rms_{q}_early"], strict=True)
                    )
                    for q in ("l", "psi")
                }
                for q in worst:
                    ratios[q].append(worst[q])
                end = "completed" if s["completed"] else f"stops at {s['stop']['time']:.1f} s"
                print(
                    f"| {name} | {remedy.name} | {v} | {end} | {worst['l']:.2f} "
                    f"| {worst['psi']:.2f} |",
                    flush=True,
                )
    print()
    print(
        f"ratios over the {len(ratios['l'])} runs: l {min(ratios['l']):.2f} to "
        f"{max(ratios['l']):.2f}, psi {min(ratios['psi']):.2f} to {max(ratios['psi']):.2f}"
    )


if __name__ == "__main__":
    main()

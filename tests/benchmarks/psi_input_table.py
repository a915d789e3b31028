"""The ψ-input tables of docs/feedforward.md (§2): ``psi_input = "wrapped"`` against
``"continuous"`` for ``ra-smc`` on the C backend, 20 s of each of the paper's scenarios (§4).

First pentagon-line's follower 3 (ψᵈ = π) over the second half: the 2π jumps of the FIS's
ψ input, the crossings of ψ = ±π by the wrapped ψ, the changes of d̂ in one period, the
RMS and peak errors and ``d_ratio`` (``RMS(d_hat - d) / RMS(d)``, components 1 / 2); then
the followers whose input changes (those starting more than half a turn from ψᵈ): their
second-half RMS e_l, RMS e_ψ and ``d_ratio`` with each input.

Run: ``.venv/bin/python tests/benchmarks/psi_input_table.py``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from runtime.base.angles import wrap_angle
from runtime.control import fuzzy
from runtime.results.metrics import metrics_table
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate

CHANGED = (("line-circle", 2), ("triangle-circle", 2), ("line-sine", 3), ("pentagon-line", 3))


def _runs(name: str) -> dict:
    sc = load_scenario(name)
    return {
        mode: simulate(
            dataclasses.replace(sc, fuzzy=dataclasses.replace(sc.fuzzy, psi_input=mode)),
            "ra-smc",
            progress=False,
            backend="c",
        ).log
        for mode in fuzzy.PSI_INPUTS
    }


def _follower_3(sc, logs: dict) -> list[str]:
    f = [x.id for x in sc.followers].index(3)
    psi_d = sc.followers[f].desired[1]
    by = {m["controller"]: m for m in metrics_table(logs) if m["follower"] == 3}
    cols: dict[str, list[str]] = {}
    for mode, log in logs.items():
        half = slice(log.t.size // 2, None)
        psi = log.psi[half, f]
        a = psi if mode == "wrapped" else psi_d + wrap_angle(psi - psi_d)
        d2 = np.abs(np.diff(log.d_hat[half, f, 1]))
        d1 = np.abs(np.diff(log.d_hat[half, f, 0]))
        m = by[mode]
        cols[mode] = [
            str(int((np.abs(np.diff(a)) > math.pi).sum())),
            str(int((np.abs(np.diff(psi)) > math.pi).sum())),
            f"{d2.max():.3g}",
            str(int((d2 > 0.3).sum())),
            f"{np.median(d2):.2g}",
            f"{d1.max():.2g}",
            f"{m['rms_l']:.2e}",
            f"{m['rms_psi']:.2e}",
            f"{m['peak_psi']:.2e}",
            f"{m['d_ratio_1']:.2f} / {m['d_ratio_2']:.2f}",
        ]
    labels = (
        "2π jumps of the FIS's ψ input",
        "crossings of ψ = ±π by the wrapped ψ",
        "largest change of d̂₂ in one period",
        "periods where d̂₂ changes by more than 0.3",
        "median change of d̂₂ in one period",
        "largest change of d̂₁ in one period",
        "RMS e_l [m]",
        "RMS e_ψ [rad]",
        "peak e_ψ [rad]",
        "d ratio 1 / 2",
    )
    rows = ['| | `"wrapped"` (before) | `"continuous"` (after) |', "|---|---|---|"]
    for i, label in enumerate(labels):
        rows.append(f"| {label} | {cols['wrapped'][i]} | {cols['continuous'][i]} |")
    return rows


def main() -> None:
    logs = {name: _runs(name) for name, _ in CHANGED}
    for line in _follower_3(load_scenario("pentagon-line"), logs["pentagon-line"]):
        print(line)
    print()
    print(
        "| scenario | follower | RMS e_l wrapped | continuous | RMS e_ψ wrapped | continuous "
        "| d ratio 1 / 2 wrapped | continuous |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, fid in CHANGED:
        by = {m["controller"]: m for m in metrics_table(logs[name]) if m["follower"] == fid}
        w, c = by["wrapped"], by["continuous"]
        print(
            f"| {name} | {fid} | {w['rms_l']:.3e} | {c['rms_l']:.3e} | {w['rms_psi']:.3e} | "
            f"{c['rms_psi']:.3e} | {w['d_ratio_1']:.3f} / {w['d_ratio_2']:.3f} | "
            f"{c['d_ratio_1']:.3f} / {c['d_ratio_2']:.3f} |"
        )


if __name__ == "__main__":
    main()

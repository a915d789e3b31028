"""The neighbourhood the first-order law's error converges to (docs/kinematic.md, §3).

On the first-order model, ``s = x^e`` and ``ṡ = (d − d̂) − κ s − η sgn(s)`` (K1-K3). Where
``|d_q − d̂_q| > η_q`` the switching term does not dominate, and ``s_q`` settles in the
neighbourhood ``|s_q| ≲ (|d_q − d̂_q| − η_q)⁺ / κ_q``. Over the second half of
``formation simulate line-circle --model kinematic`` (ra-smc, C backend), this prints per
follower and component: the share of the periods with ``|d − d̂| > η``, the predicted
size of the neighbourhood (the RMS of ``(|d − d̂| − η)⁺ / κ``) and the measured one (the
RMS of ``|s|``), then the largest of each.

Run: ``.venv/bin/python tests/benchmarks/kinematic_neighbourhood.py [--duration S]``.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    sc = dataclasses.replace(
        load_scenario("line-circle"), model="kinematic", duration=args.duration
    )
    run = simulate(sc, "ra-smc", progress=False, backend="c")
    cfg = sc.controller
    log = run.log
    half = log.t >= log.t[-1] / 2
    kappa, eta = np.asarray(cfg.kappa, float), np.asarray(cfg.eta, float)
    for j, fid in enumerate(log.follower_ids):
        gap = np.abs(log.d[half, j, :] - log.d_hat[half, j, :])  # (n, 2)
        s = np.abs(log.s[half, j, :])
        for q, name in enumerate(("l", "psi")):
            share = 100.0 * float(np.mean(gap[:, q] > eta[q]))
            excess = np.maximum(gap[:, q] - eta[q], 0.0) / kappa[q]
            print(
                f"follower {int(fid)} {name}: |d - d_hat| > eta in {share:.1f} % of the periods; "
                f"RMS neighbourhood predicted {_rms(excess):.4f}, measured {_rms(s[:, q]):.4f}; "
                f"largest predicted {excess.max():.4f}, measured {s[:, q].max():.4f}"
            )


if __name__ == "__main__":
    main()

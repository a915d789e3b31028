"""docs/physics.md's numbers on the paper's line-circle (§4.1) and physics: what the
eq. (3) run asks of the robots, eq. (3) with the bounds a wheel can give, and the run on
MuJoCo's default robot. ``python tests/physics/line_circle_limits.py``."""

from __future__ import annotations

import numpy as np

from runtime.scenario.spec import load_scenario, parse_scenario, scenario_path
from runtime.sim.simulate import simulate


def _bounded(alpha: float, beta: float) -> object:
    text = scenario_path("line-circle").read_text()
    text += f"\n[actuators]\nlimit = [{alpha}, {beta}]\n"
    return parse_scenario(text, str(scenario_path("line-circle")))


def main() -> None:
    lc = load_scenario("line-circle")
    model = simulate(lc, "ra-smc", progress=False)
    u = np.abs(model.log.arrays()["u_plant"][:100, 1:, :])  # followers, first 0.1 s
    print(
        f"eq3: the followers' peak |alpha| {u[:, :, 0].max():.0f} m/s^2, "
        f"|beta| {u[:, :, 1].max():.0f} rad/s^2 in the first tenth of a second"
    )
    for alpha, beta in ((8.0, 150.0), (20.0, 500.0)):
        run = simulate(_bounded(alpha, beta), "ra-smc", progress=False)
        e = run.log.l[run.log.n_samples // 2 :] - lc.desired()[:, 0]
        end = (
            f"stopped at t = {run.stop.time:.1f} s ({run.stop.reason})"
            if run.stop
            else (f"completed, RMS e_l (second half) {np.sqrt(np.mean(e**2, axis=0)).max():.1e} m")
        )
        print(f"eq3 with limit [{alpha:g}, {beta:g}]: {end}")
    physics = simulate(lc, "ra-smc", progress=False, plant="mujoco")
    assert physics.stop is not None
    print(f"mujoco: stopped at t = {physics.stop.time:.2f} s ({physics.stop.reason})")


if __name__ == "__main__":
    main()

"""docs/physics.md's numbers on the paper's line-circle (§4.1) and physics: what the
eq. (3) run asks of the robots, eq. (3) with input bounds, what a wheel can give, and
the run on MuJoCo for the default robot and robots around it (the C loop over MuJoCo,
``--backend c``). ``python tests/physics/line_circle_limits.py``."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from runtime.scenario.spec import Scenario, load_scenario, parse_scenario, scenario_path  # noqa: E402
from runtime.sim.simulate import Run, simulate  # noqa: E402

#: The cross-check's ideal robot (tests/physics/test_mujoco_plant.py): wheels that neither
#: slip nor saturate, almost massless, small (they do not tip the robot).
IDEAL = (
    "wheel_mass = 1e-4\narmature = 1e-7\nwheel_radius = 0.005\nwheel_friction = 10.0\n"
    "torque_limit = 1000.0\nnoslip_iterations = 20\ncontact_time = 0.002\n"
)
#: Robots around the default: the disc's inertia m r^2 / 2 or a quarter of m r^2 (mass
#: nearer the centre), the default motor's torque or half as much again, rubber's
#: friction or a grippier tyre's.
ROBOTS = [
    f"inertia = {J}\ntorque_limit = {tau}\nwheel_friction = {mu}\n"
    for J in (0.000625, 0.0003125)
    for tau in (0.04, 0.06)
    for mu in (1.0, 1.5)
]

#: The default robot under other numerics: stiff contacts with the no-slip solver,
#: MuJoCo's implicit integrator, four physics steps per controller period.
NUMERICS = [
    "contact_time = 0.004\nnoslip_iterations = 20\n",
    'integrator = "implicitfast"\n',
    "substeps = 4\n",
]


def _scenario(limit: tuple[float, float] | None = None, plant: str | None = None) -> Scenario:
    text = scenario_path("line-circle").read_text()
    if limit is not None:
        text += f"\n[actuators]\nlimit = [{limit[0]}, {limit[1]}]\n"
    if plant is not None:
        text += f'\n[plant]\nuse = "mujoco"\n[plant.mujoco]\n{plant}'
    return parse_scenario(text, str(scenario_path("line-circle")))


def _end(run: Run, lc: Scenario) -> str:
    if run.stop is not None:
        return f"stopped at t = {run.stop.time:.2f} s ({run.stop.reason})"
    e = run.log.l[run.log.n_samples // 2 :] - lc.desired()[:, 0]
    return f"completed, RMS e_l (second half) {np.sqrt(np.mean(e**2, axis=0)).max():.1e} m"


def main() -> None:
    lc = load_scenario("line-circle")
    model = simulate(lc, "ra-smc", progress=False, backend="c")
    u = np.abs(model.log.arrays()["u_plant"][:100, 1:, :])  # followers, first 0.1 s
    print(
        f"eq3: the followers' peak |alpha| {u[:, :, 0].max():.0f} m/s^2, "
        f"|beta| {u[:, :, 1].max():.0f} rad/s^2 in the first tenth of a second"
    )
    e_l = model.log.l[0] - lc.desired()[:, 0]
    e_psi = np.angle(np.exp(1j * (model.log.psi[0] - lc.desired()[:, 1])))
    print(
        "eq3: initial errors per follower: e_l "
        + " ".join(f"{v:.2f}" for v in e_l)
        + " m, e_psi "
        + " ".join(f"{v:.2f}" for v in e_psi)
        + " rad"
    )
    q = model.log.arrays()["q"]
    gap = np.hypot(q[:, 1, 0] - q[:, 2, 0], q[:, 1, 1] - q[:, 2, 1]).min()
    print(f"eq3: closest centres of followers 2 and 3 {gap:.3f} m (bodies touch at 0.1 m)")
    for limit in ((8.0, 150.0), (20.0, 150.0), (8.0, 500.0), (10.0, 300.0)):
        run = simulate(_scenario(limit), "ra-smc", progress=False, backend="c")
        print(f"eq3 with limit [{limit[0]:g}, {limit[1]:g}]: {_end(run, lc)}")
    m, J, rho, b, tau = 0.5, 0.000625, 0.02, 0.08, 0.04
    print(
        f"default robot: traction |alpha| <= mu g = {9.81:.2f} m/s^2 (mu = 1); its motors "
        f"|alpha| <= {2 * tau / rho / m:.0f} m/s^2 at beta = 0, "
        f"|beta| <= {2 * tau / rho * b / 2 / J:.0f} rad/s^2 at alpha = 0"
    )
    physics = simulate(lc, "ra-smc", progress=False, plant="mujoco", backend="c")
    print(f"mujoco: {_end(physics, lc)}")
    a = physics.log.arrays()
    late = (a["t"] >= 1.0) & (a["t"] < 2.6)
    print(
        f"mujoco: follower 2 asks up to |alpha| {np.abs(a['u'][late, 0, 0]).max():.0f} m/s^2, "
        f"|beta| {np.abs(a['u'][late, 0, 1]).max():.0f} rad/s^2 between 1 and 2.6 s"
    )
    for robot in ROBOTS + NUMERICS:
        run = simulate(_scenario(plant=robot), "ra-smc", progress=False, backend="c")
        words = robot.strip().replace("\n", ", ")
        print(f"mujoco {words}: {_end(run, lc)}")
    for limit, extra, what in (
        (None, "stop_on_contact = false\nslip_time = 20.0\n", "no contact or slip stops"),
        (None, IDEAL, "ideal robot"),
        ((10.0, 300.0), IDEAL, "ideal robot, limit [10, 300]"),
        ((10.0, 300.0), IDEAL + 'disturbance = "none"\n', "ideal robot, limit [10, 300], no pi"),
    ):
        run = simulate(_scenario(limit, extra), "ra-smc", progress=False, backend="c")
        print(f"mujoco {what}: {_end(run, lc)}")
    per_wheel = m * 10.0 / 2 + J * 300.0 / b
    print(
        f"limit [10, 300] on the default robot: {per_wheel:.2f} N per wheel, "
        f"{per_wheel * rho:.3f} N m, friction coefficient {per_wheel / (m * 9.81 / 2):.2f}"
    )
    assert math.isfinite(per_wheel)


if __name__ == "__main__":
    main()

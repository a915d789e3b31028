"""l-l followers on the C simulation backend: a team mixing Desai's two schemes.

The library holds two controllers: the l-psi one of ``csim_driver.c`` and the l-l one
rendered into ``ll/`` behind ``csim_ll.c`` (its own translation unit, its external functions
renamed ``fsim_ll_fsmc_*``). ll-triangle's logs are the Python backend's bit for bit under
every variant, and a run that stops (the l-l follower's castor collinear with its reference
robots, or within r of robot j) stops at the same period for the same reason.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess

import numpy as np
import pytest

from runtime.ccode.reals import strict_flags
from runtime.control.sliding_mode import VARIANTS
from runtime.scenario.spec import Scenario, load_scenario
from runtime.sim import csim
from runtime.sim.simulate import simulate, with_overrides
from runtime.team.step import load_team_models, team_plant_function

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

#: Every array of the log (runtime/team/log.py) the two backends fill.
LOGGED = (
    "t", "q", "dq", "l", "psi", "s", "u", "d", "d_hat", "theta_norm", "u_leader",
    "l_seen", "psi_seen", "x_seen", "leader_seen", "u_plant", "at_limit",
)  # fmt: skip


def _assert_same(py, c) -> None:
    assert py.n_samples == c.n_samples
    for name in LOGGED:
        np.testing.assert_array_equal(getattr(py, name), getattr(c, name), err_msg=name)


@pytest.mark.parametrize("variant", VARIANTS)
def test_ll_triangle_logs_are_the_python_backends_bit_for_bit(variant):
    sc = with_overrides(load_scenario("ll-triangle"), duration=1.0)
    py = simulate(sc, variant, progress=False)
    c = simulate(sc, variant, progress=False, backend="c")
    assert py.completed and c.completed and py.log.n_samples == 1000
    _assert_same(py.log, c.log)
    assert np.all(np.isfinite(c.log.u)) and float(np.max(np.abs(c.log.u[:, 1]))) > 0.0


def _moved(sc: Scenario, pose: tuple[float, float, float], desired: tuple[float, float]):
    """ll-triangle with the l-l follower (robot 3) starting at ``pose``, desired ``desired``."""
    followers = list(sc.followers)
    followers[1] = dataclasses.replace(followers[1], pose=pose, desired=desired)
    return dataclasses.replace(sc, followers=tuple(followers))


@pytest.mark.parametrize(
    "pose, desired, reason, periods",
    [
        # l_13^d = 0.9 next to l_23^d = 0.4: the follower swings through the line of
        # robots 1 and 2 (|sin gamma_k| < SIN_GAMMA_MIN at 0.815 s)
        ((1.0, 0.5, np.pi), (0.9, 0.4), "collinear with its two reference robots", 815),
        # castor 0.03 m from robot 2's centre (0.8, -0.4): l_23 <= r at once
        ((0.83 - 0.05, -0.4, 0.0), (0.4, 0.4), "follower 3: l = 0.03 m <= r", 0),
    ],
)
def test_a_stop_of_the_ll_follower_is_the_python_backends(pose, desired, reason, periods):
    sc = _moved(with_overrides(load_scenario("ll-triangle"), duration=1.0), pose, desired)
    py = simulate(sc, "ra-smc", progress=False)
    c = simulate(sc, "ra-smc", progress=False, backend="c")
    assert py.stop is not None and c.stop is not None
    assert py.stop == c.stop and reason in py.stop.reason and py.stop.follower == 3
    assert py.log.n_samples == periods
    _assert_same(py.log, c.log)


def test_the_ll_unit_compiles_with_the_strict_flags(tmp_path):
    """csim_driver.c and csim_ll.c of a mixed team: -std=c99 -pedantic -Wall -Wextra -Werror."""
    sc = load_scenario("ll-triangle")
    team = load_team_models(sc)
    files = csim.sources(sc, team.lpsi, team_plant_function(sc, team), team.ll)
    assert "ll/fsmc_controller.h" in files and "csim_ll.c" in files
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text, encoding="utf-8")
    for unit in ("csim_driver.c", "csim_ll.c"):
        subprocess.run(
            ["gcc", *strict_flags("double"), "-ffp-contract=off", "-fPIC", "-I", str(tmp_path),
             "-c", str(tmp_path / unit), "-o", str(tmp_path / f"{unit}.o")],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
    nm = subprocess.run(
        ["nm", "-g", "--defined-only", str(tmp_path / "csim_ll.c.o")],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    exported = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    assert "fsim_ll_fsmc_step" in exported and "fsmc_step" not in exported

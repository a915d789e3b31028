"""docs/scenarios.md's table of defaults is what a scenario file with only the required
keys gets (runtime/scenario/spec.py)."""

from __future__ import annotations

import math
import re
from pathlib import Path

from runtime.scenario.spec import load_scenario

ROOT = Path(__file__).resolve().parents[2]
MINIMAL = """name = "minimal"
[leader]
pose = [0.0, 0.0, 0.0]
v = 0.5
w = 0.0
[[followers]]
id = 2
pose = [-0.5, 0.0, 0.0]
desired = [0.5, 3.14159]
"""


def _table() -> dict[str, str]:
    doc = (ROOT / "docs" / "scenarios.md").read_text(encoding="utf-8")
    part = doc[doc.index("## Every default") :]
    rows = re.findall(r"^\| `([^`]+)` \| ([^|]+) \|", part, re.M)
    return {key: value.strip() for key, value in rows}


def _value(text: str) -> object:
    if text == "none":
        return None
    text = text.strip("`")
    if text.startswith('"'):
        return text.strip('"')
    if text.startswith("["):
        return [float(v) for v in text.strip("[]").split(",")]
    return float(text)


def test_every_documented_default_is_the_codes(tmp_path):
    path = tmp_path / "minimal.toml"
    path.write_text(MINIMAL)
    sc = load_scenario(path)
    f = sc.followers[0]
    limit = sc.leader.actuators.limit
    actual = {
        "model": sc.model,
        "model_ll": sc.model_ll,
        "radius": sc.radius,
        "duration": sc.duration,
        "dt": sc.dt,
        "controller_period": sc.controller_period,
        "speed_limit": sc.speed_limit,
        "leader.id": sc.leader.id,
        "followers[].leader": f.leader,
        "disturbance.leader.amplitude": sc.leader.disturbance.amplitude,
        "disturbance.leader.omega": sc.leader.disturbance.omega,
        "disturbance.leader.phase": sc.leader.disturbance.phase,
        "disturbance.follower.amplitude": f.disturbance.amplitude,
        "disturbance.follower.omega": f.disturbance.omega,
        "disturbance.follower.phase": f.disturbance.phase,
        "delta.low": sc.delta.low,
        "delta.high": sc.delta.high,
        "delta.seed": sc.delta.seed,
        "sensing.noise.position": f.sensing.position,
        "sensing.noise.angle": f.sensing.angle,
        "sensing.noise.rate": f.sensing.rate,
        "communication.delay": f.communication.delay,
        "communication.loss": f.communication.loss,
        "actuators.limit": None if all(math.isinf(v) for v in limit) else list(limit),
        "controller.variant": sc.controller.variant,
        "controller.lambda": list(sc.controller.lam),
        "controller.kappa": list(sc.controller.kappa),
        "controller.eta": list(sc.controller.eta),
        "controller.gamma": list(sc.controller.gamma),
        "controller.boundary": sc.controller.boundary,
        "controller.adaptation.law": sc.controller.adaptation,
        "fuzzy.psi_input": sc.fuzzy.psi_input,
    }
    table = _table()
    assert set(table) == set(actual)
    for key, text in table.items():
        want, got = _value(text), actual[key]
        if isinstance(got, tuple):  # an amplitude: the same on x, y and theta
            assert len(set(got)) == 1, key
            got = got[0]
        assert got == want, (key, got, want)

"""The conditions a run actually had: the scenario's disturbances (eq. 31), parameter
variation (eq. 30) and imperfections (sensing, communication, actuators), defaults
included, and the scenario values the model ignores.

A scenario file may leave every one of these out: a run then gets the paper's
``pi`` (leader ``0.5 sin(2 pi t)``, followers ``0.2 sin(pi t)`` on x, y and theta), a
Delta drawn on ``(-0.15, 0.15)`` with seed 0 and ideal sensing, links and actuators
(docs/scenarios.md). :func:`effective_conditions` states them as data (``metrics.json``'s
``conditions``), :func:`summary_line` in one line, and :func:`ignored_by_model` lists what
a model's own assumptions (:class:`runtime.model.facts.ModelFacts`) make no difference to:
a disturbance under ``disturbance = "none"``, a Delta under ``parameter_variation = false``.
"""

from __future__ import annotations

import math

from runtime.model.facts import ModelFacts
from runtime.scenario.disturbances import ExternalDisturbance
from runtime.scenario.spec import FollowerSpec, LeaderSpec, Scenario


def _robots(scenario: Scenario) -> list[LeaderSpec | FollowerSpec]:
    return [scenario.leader, *scenario.followers]


def _pi_json(pi: ExternalDisturbance) -> dict:
    return {"amplitude": list(pi.amplitude), "omega": pi.omega, "phase": pi.phase}


def _pi_text(pi: ExternalDisturbance) -> str:
    amp = pi.amplitude
    if not any(amp):
        return "0"
    a = (
        f"{amp[0]:g}"
        if amp[0] == amp[1] == amp[2]
        else "[" + ", ".join(f"{v:g}" for v in amp) + "]"
    )
    w = pi.omega / math.pi
    omega = "π" if w == 1 else f"{w:g}π"
    phase = f" + {pi.phase:g}" if pi.phase else ""
    return f"{a} sin({omega} t{phase})"


def effective_conditions(scenario: Scenario) -> dict:
    """Per robot id: the disturbance ``pi`` of eq. (31); the Delta range and seed of
    eq. (30) and the robots whose Delta is fixed; the imperfections (sensing noise per robot,
    the link into each follower, each robot's input bounds, ``null`` for none) and whether
    all of them are the paper's ideal."""
    ids = scenario.robot_ids
    fixed = {str(r.id): list(r.delta) for r in _robots(scenario) if r.delta is not None}
    sensing = scenario.sensing()
    links = scenario.communication()
    actuators = scenario.actuators()
    ideal = (
        all(s.ideal for s in sensing)
        and all(c.ideal for c in links)
        and all(a.ideal for a in actuators)
    )
    return {
        "disturbance": {
            str(n): _pi_json(pi) for n, pi in zip(ids, scenario.disturbances(), strict=True)
        },
        "delta": {
            "low": scenario.delta.low,
            "high": scenario.delta.high,
            "seed": scenario.delta.seed,
            "fixed": fixed,
        },
        "imperfections": {
            "ideal": ideal,
            "sensing": {
                str(n): {"position": s.position, "angle": s.angle, "rate": s.rate}
                for n, s in zip(ids, sensing, strict=True)
            },
            "communication": {
                str(n): {"delay": c.delay, "loss": c.loss}
                for n, c in zip(scenario.follower_ids, links, strict=True)
            },
            "actuators": {
                str(n): [None if math.isinf(v) else v for v in a.limit]
                for n, a in zip(ids, actuators, strict=True)
            },
        },
    }


def ignored_by_model(scenario: Scenario, facts: ModelFacts) -> list[str]:
    """One sentence per scenario setting that ``facts``' model makes no difference to."""
    out = []
    where = f"scenario {scenario.name!r}"
    if facts.disturbance == "none":
        robots = [
            str(n)
            for n, pi in zip(scenario.robot_ids, scenario.disturbances(), strict=True)
            if any(pi.amplitude)
        ]
        if robots:
            out.append(
                f"{where} sets a disturbance pi (eq. 31) on robot(s) {', '.join(robots)}, but "
                f'model {facts.name!r} has disturbance = "none": it is ignored'
            )
    if not facts.parameter_variation:
        fixed = any(r.delta is not None and any(r.delta) for r in _robots(scenario))
        if scenario.delta.low != 0.0 or scenario.delta.high != 0.0 or fixed:
            out.append(
                f"{where} sets a parameter variation Delta (eq. 30: [{scenario.delta.low:g}, "
                f"{scenario.delta.high:g}]{' and fixed draws' if fixed else ''}), but model "
                f"{facts.name!r} has parameter_variation = false: it is ignored"
            )
    return out


def summary_line(scenario: Scenario, facts: ModelFacts) -> str:
    """The run's conditions in one line: the model, ``pi`` of the leader and of the
    followers, the Delta range, the imperfections."""
    dists = scenario.disturbances()
    followers = {_pi_text(pi) for pi in dists[1:]}
    pi = f"leader {_pi_text(dists[0])}, followers " + (
        followers.pop() if len(followers) == 1 else "per robot"
    )
    if facts.disturbance == "none":
        pi += " (ignored: the model has none)"
    delta = f"[{scenario.delta.low:g}, {scenario.delta.high:g}] seed {scenario.delta.seed}"
    if not facts.parameter_variation:
        delta += " (ignored: the model has none)"
    ideal = effective_conditions(scenario)["imperfections"]["ideal"]
    return (
        f"{scenario.name} on {facts.title}: disturbance pi {pi}; Delta {delta}; "
        f"imperfections {'none (the paper ideal)' if ideal else 'set (see metrics.json)'}"
    )


__all__ = ["effective_conditions", "ignored_by_model", "summary_line"]

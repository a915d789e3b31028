"""Close a scenario's loop through FMUs with fmpy as the master (docs/fmi.md).

    formation export-fmu --fmi 2 --out fmu/controller
    formation export-fmu --fmi 2 --plant line-circle --out fmu/plant
    python docs/examples/fmi_closed_loop.py fmu/controller/fsmc_paper.fmu \
        fmu/plant/plant_line_circle.fmu --scenario line-circle --duration 2

One controller FMU instance per follower, one plant FMU for the team. Each period
``T`` (Gauss-Seidel: the controllers, then the plant): every controller reads its
leader's state and applied input and its own state from the plant's outputs and steps
(``fsmc_step``), then the plant takes the followers' ``u`` and steps (eq. 3). With
``--compare`` the run is compared with ``formation simulate`` of the same scenario and
the largest differences in l and psi are printed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave


class Slave:
    """One instance of an FMU: set and get by variable name, FMI 2 or 3 alike."""

    def __init__(self, path: str | Path, name: str, unzipped: str | None = None) -> None:
        md = read_model_description(str(path))
        self.fmi3 = md.fmiVersion.startswith("3")
        self.unzipped = unzipped or extract(str(path))
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = cls(
            guid=md.guid,
            unzipDirectory=self.unzipped,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.step_size = float(md.defaultExperiment.stepSize)
        self.fmu.instantiate()

    def refs(self, prefix: str, n: int) -> list[int]:
        return [self.vr[f"{prefix}[{k}]"] for k in range(1, n + 1)]

    def initialize(self, start: float = 0.0) -> None:
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=start)
        else:
            self.fmu.setupExperiment(startTime=start)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, refs: list[int], values: object) -> None:
        vals = [float(v) for v in np.ravel(values)]
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(refs, vals)

    def get(self, refs: list[int]) -> np.ndarray:
        return np.array((self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(refs))

    def set_int(self, name: str, value: int) -> None:
        (self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger)([self.vr[name]], [value])

    def get_int(self, name: str) -> int:
        return int((self.fmu.getInt32 if self.fmi3 else self.fmu.getInteger)([self.vr[name]])[0])

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def closed_loop(
    controller: str | Path,
    plant: str | Path,
    team: list[dict],
    duration: float,
    variant: int | None = None,
) -> dict[str, np.ndarray]:
    """Run the loop for ``duration``; ``team`` lists the followers in order, each
    ``{"id", "leader", "desired"}`` (robot numbers). Returns per period the l, psi, u and
    s every controller output (``(n, F)``, ``(n, F, 2)``) and every robot's state
    ``x`` (``(n, N, 6)``) at the start of the period."""
    plant_fmu = Slave(plant, "plant")
    ctrl_unzipped = extract(str(controller))
    ctrls = [Slave(controller, f"follower_{f['id']}", ctrl_unzipped) for f in team]
    T = plant_fmu.step_size
    robots = sorted({f["id"] for f in team} | {f["leader"] for f in team})
    x_refs = {n: plant_fmu.refs(f"robot_{n}.x", 6) for n in robots}
    applied = {n: plant_fmu.refs(f"robot_{n}.applied", 2) for n in robots}
    u_in = [plant_fmu.refs(f"robot_{f['id']}.u", 2) for f in team]
    plant_fmu.initialize()
    for c, f in zip(ctrls, team, strict=True):
        if variant is not None:
            c.set_int("variant", variant)
        c.initialize()
        c.set(c.refs("desired", 2), f["desired"])
    n_periods = max(int(round(duration / T)), 1)
    F = len(team)
    out = {
        "l": np.zeros((n_periods, F)),
        "psi": np.zeros((n_periods, F)),
        "u": np.zeros((n_periods, F, 2)),
        "s": np.zeros((n_periods, F, 2)),
        "x": np.zeros((n_periods, len(robots), 6)),
    }
    io = [
        (c.refs("leader", 6), c.refs("follower", 6), c.refs("leader_input", 2),
         [c.vr["l"], c.vr["psi"]], c.refs("u", 2), c.refs("s", 2))
        for c in ctrls
    ]  # fmt: skip
    for n in range(n_periods):
        t = n * T
        x = {r: plant_fmu.get(x_refs[r]) for r in robots}
        out["x"][n] = [x[r] for r in robots]
        for k, (c, f) in enumerate(zip(ctrls, team, strict=True)):
            lead, own, lead_u, rel, u, s = io[k]
            c.set(lead, x[f["leader"]])
            c.set(own, x[f["id"]])
            c.set(lead_u, plant_fmu.get(applied[f["leader"]]))
            c.step(t, T)
            out["l"][n, k], out["psi"][n, k] = c.get(rel)
            out["u"][n, k] = c.get(u)
            out["s"][n, k] = c.get(s)
            plant_fmu.set(u_in[k], out["u"][n, k])
        plant_fmu.step(t, T)
    for c in ctrls:
        c.close()
    plant_fmu.close()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("controller", help="the controller FMU (formation export-fmu)")
    p.add_argument("plant", help="the plant FMU (formation export-fmu --plant SCENARIO)")
    p.add_argument("--scenario", default="line-circle")
    p.add_argument("--duration", type=float, default=2.0)
    p.add_argument("--controller-variant", default="ra-smc")
    p.add_argument("--compare", action="store_true", help="compare with formation simulate")
    args = p.parse_args(argv)
    from runtime.control.sliding_mode import VARIANTS
    from runtime.scenario.spec import load_scenario
    from runtime.sim.simulate import simulate, with_overrides

    sc = with_overrides(load_scenario(args.scenario), duration=args.duration)
    ids = sc.robot_ids
    team = [{"id": f.id, "leader": f.leader, "desired": list(f.desired)} for f in sc.followers]
    out = closed_loop(
        args.controller, args.plant, team, sc.duration, VARIANTS.index(args.controller_variant)
    )
    result: dict[str, object] = {"periods": len(out["l"]), "final_l": out["l"][-1].tolist()}
    if args.compare:
        log = simulate(sc, args.controller_variant, progress=False).log
        n = min(len(log.l), len(out["l"]))
        result["max_abs_error_l"] = float(np.max(np.abs(out["l"][:n] - log.l[:n])))
        result["max_abs_error_psi"] = float(np.max(np.abs(out["psi"][:n] - log.psi[:n])))
        result["robots"] = list(ids)
    json.dump(result, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())

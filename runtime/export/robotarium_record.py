"""A Robotarium run's record read back and set beside our own simulation.

The record is the ``formation_record.npz`` an exported experiment writes (on the testbed
or in its simulator) or ``formation simulate --plant robotarium`` writes
(:class:`runtime.export.robotarium_loop.FormationLoop`): per testbed step the poses, the
commands asked for and sent, the controllers' codes and the errors ``e_l = l - l^d``,
``e_psi = wrap(psi - psi^d)`` (eq. 4-6). :func:`compare_run` reads one, checks it is of
the scenario, and computes the RMS of ``e_l`` and ``e_psi`` over the second half for the
record and for the scenario's run in :func:`runtime.sim.simulate.simulate` (the model's
plant, RK4 of eq. 1, with the scenario's Delta draws and disturbances).
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from runtime.base.angles import wrap_angle
from runtime.base.errors import FormationError
from runtime.scenario.spec import Scenario, load_scenario

#: The arrays a record must hold.
RECORD_KEYS = ("t", "poses", "u_sent", "codes", "e_l", "e_psi", "desired")


@dataclass(frozen=True)
class RunComparison:
    """RMS errors over the second half, per follower: the record's and our simulation's."""

    scenario: str
    follower_ids: tuple[int, ...]
    steps: int
    record_rms_l: tuple[float, ...]
    record_rms_psi: tuple[float, ...]
    sim_rms_l: tuple[float, ...]
    sim_rms_psi: tuple[float, ...]
    refused: int
    wheel_limited: int


def read_record(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a record (NPZ, no pickles); a clear error naming what is missing."""
    try:
        with np.load(path, allow_pickle=False) as data:
            rec = {k: np.asarray(data[k]) for k in data.files}
    except FileNotFoundError:
        raise FormationError(f"{path}: no such file") from None
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise FormationError(f"{path}: not a record of a Robotarium run (NPZ): {exc}") from None
    missing = [k for k in RECORD_KEYS if k not in rec]
    if missing:
        raise FormationError(f"{path}: not a Robotarium run's record: no {', '.join(missing)}")
    return rec


def _steps(rec: dict[str, np.ndarray]) -> int:
    n = int(rec["e_l"].shape[0])
    if "steps_run" in rec:
        n = min(n, int(rec["steps_run"]))
    return n


def record_rms(rec: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """RMS ``e_l`` and ``e_psi`` over the second half of the steps run, per follower."""
    n = _steps(rec)
    half = n // 2
    el, ep = rec["e_l"][half:n], rec["e_psi"][half:n]
    return np.sqrt(np.mean(el**2, axis=0)), np.sqrt(np.mean(ep**2, axis=0))


def compare_run(path: Path, scenario: str | Path | Scenario) -> RunComparison:
    """The record at ``path`` beside the scenario's simulation (module docstring)."""
    from runtime.sim.simulate import simulate

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    rec = read_record(path)
    if "scenario" in rec and str(rec["scenario"]) != sc.name:
        raise FormationError(
            f"{path} is a run of scenario {str(rec['scenario'])!r}, not {sc.name!r}"
        )
    desired = np.asarray(rec["desired"], dtype=float)
    if desired.shape != (len(sc.followers), 2) or not np.allclose(desired, sc.desired()):
        raise FormationError(f"{path}: its followers' desired states are not those of {sc.name!r}")
    rl, rp = record_rms(rec)
    run = simulate(sc, sc.controller.variant, progress=False)
    log = run.log
    t = np.asarray(log.t, dtype=float)
    keep = t >= 0.5 * float(t[-1]) if t.size else np.zeros(0, dtype=bool)
    e_l = np.asarray(log.l, dtype=float)[keep] - log.desired[:, 0]
    e_psi = wrap_angle(np.asarray(log.psi, dtype=float)[keep] - log.desired[:, 1])
    n = _steps(rec)
    return RunComparison(
        sc.name,
        sc.follower_ids,
        n,
        tuple(float(v) for v in rl),
        tuple(float(v) for v in rp),
        tuple(float(v) for v in np.sqrt(np.mean(e_l**2, axis=0))),
        tuple(float(v) for v in np.sqrt(np.mean(np.asarray(e_psi) ** 2, axis=0))),
        int(np.count_nonzero(rec["codes"][:n])),
        int(np.count_nonzero(np.any(rec.get("wheel_limited", np.zeros((n, 1)))[:n], axis=1))),
    )

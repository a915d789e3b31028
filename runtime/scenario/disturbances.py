"""Uncertainties of the plant: parameter variations Delta (eq. 30), disturbances pi (eq. 31).

Glossary (paper symbols, eq. 3):

- ``Delta_n = diag(eps_n, eps'_n)``  relative variation of mass and inertia of robot
  ``n``; the plant sees ``B (I + Delta) u``. Eq. 30 draws both entries as
  ``0.3 rand() - 0.15``, i.e. uniform on (-0.15, 0.15), once per robot per run.
- ``pi_n(t) = [pi_nx, pi_ny, pi_ntheta]``  mixed model uncertainty / external
  disturbance, added to ``ddq``. Eq. 31: leader ``0.5 sin(2 pi t)`` and followers
  ``0.2 sin(pi t)`` in all three components.

Draws. ``Delta`` of robot ``n`` comes from its own generator
``numpy.random.default_rng([seed, n])`` (a ``SeedSequence`` of the scenario's
seed and the paper's robot number), so a draw depends only on ``(seed, n)``:
every controller of a comparison sees the same ``Delta`` (the paper's
comparison keeps everything but the controller), and adding, removing or
reordering robots does not change the others' draws. NumPy's ``uniform`` is
half-open ``[low, high)``; the paper's ``rand()`` is open, a difference of
probability ~1e-16 per draw.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ExternalDisturbance:
    """``pi(t) = amplitude * sin(omega t + phase)`` per component ``[x, y, theta]`` (eq. 31)."""

    amplitude: tuple[float, float, float]
    omega: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        if len(self.amplitude) != 3:
            raise ValueError("amplitude needs three components [x, y, theta]")
        if not all(math.isfinite(v) for v in (*self.amplitude, self.omega, self.phase)):
            raise ValueError("amplitude, omega and phase must be finite")

    def value(self, t: float | np.ndarray) -> np.ndarray:
        """``pi(t)``: ``(3,)`` for a scalar ``t``, ``(T, 3)`` for an array."""
        t = np.asarray(t, dtype=float)
        return np.sin(self.omega * t + self.phase)[..., None] * np.asarray(self.amplitude)


#: Eq. 31, leader: 0.5 sin(2 pi t) in x, y and theta.
PAPER_LEADER_PI = ExternalDisturbance((0.5, 0.5, 0.5), 2.0 * math.pi)
#: Eq. 31, followers: 0.2 sin(pi t) in x, y and theta.
PAPER_FOLLOWER_PI = ExternalDisturbance((0.2, 0.2, 0.2), math.pi)
#: No disturbance.
NO_PI = ExternalDisturbance((0.0, 0.0, 0.0), 0.0)


@dataclass(frozen=True)
class DeltaSpec:
    """Eq. 30: ``eps, eps'`` uniform on ``(low, high)`` drawn with ``seed`` (module docstring)."""

    low: float = -0.15
    high: float = 0.15
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low <= self.high):
            raise ValueError(f"need finite low <= high, got ({self.low}, {self.high})")
        if self.low <= -1.0:
            raise ValueError("low must be > -1 (I + Delta must stay positive)")
        if self.seed < 0:
            raise ValueError("seed must be >= 0")


def draw_delta(
    spec: DeltaSpec,
    robot_ids: Sequence[int],
    fixed: Mapping[int, tuple[float, float]] | None = None,
) -> np.ndarray:
    """``[eps_n, eps'_n]`` for each robot, ``(N, 2)``, in the order of ``robot_ids``.

    ``fixed`` maps a robot number to a given pair, which replaces its draw.
    """
    fixed = fixed or {}
    out = np.empty((len(robot_ids), 2))
    for j, n in enumerate(robot_ids):
        if n in fixed:
            out[j] = fixed[n]
        else:
            rng = np.random.default_rng([spec.seed, int(n)])
            out[j] = rng.uniform(spec.low, spec.high, size=2)
    return out


def disturbance_arrays(
    specs: Sequence[ExternalDisturbance],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stack the specs for vectorised use: amplitude ``(N, 3)``, omega ``(N,)``, phase ``(N,)``."""
    amp = np.array([s.amplitude for s in specs], dtype=float).reshape(len(specs), 3)
    omega = np.array([s.omega for s in specs], dtype=float)
    phase = np.array([s.phase for s in specs], dtype=float)
    return amp, omega, phase

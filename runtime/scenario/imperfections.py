"""Beyond the paper's ideal conditions: sensing noise, the communication link, actuator limits.

The paper assumes (§3) perfect knowledge of the leader's state, no delay and, implicitly,
unbounded inputs. Three scenario tables lift each assumption (:mod:`runtime.scenario.spec`);
their defaults are the ideal conditions and give the paper's runs bit for bit.

- ``[sensing]``: every robot measures its own state ``X_n + e_n``, with Gaussian noise
  ``e_n`` of standard deviations ``position`` (x, y), ``angle`` (theta) and ``rate``
  (xdot, ydot, thetadot). A follower's controller sees its own measured state and, over
  the link, its leader's measured state; the leader's tracker sees its true state.
- ``[communication]``: the message of robot ``i`` at period ``n`` is
  ``[q_i + e, dq_i + e, U_prev_i]`` (its measured state and the input applied to it in
  the previous period, zero before the first). The link into follower ``k`` delivers the
  message of period ``m`` at period ``m + delay`` (``delay`` a whole number of controller
  periods) unless it is lost (probability ``loss``, independently per message); the
  follower keeps the last message it received. Before the first message arrives it holds
  the leader's initial state (the scenario's pose, at rest) and ``U_prev = 0``.
- ``[actuators]``: ``limit = [alpha_max, beta_max]`` clips each robot's input at the
  plant, ``|alpha| <= alpha_max``, ``|beta| <= beta_max`` (``inf``: no limit).

Random streams. Both backends use the same numbers, generated here with NumPy and passed
to the C backend as arrays, one chunk of periods at a time. A stream is cut into blocks
of :data:`BLOCK` periods; block ``b`` of robot (or follower) number ``n`` comes from
``numpy.random.default_rng([seed, n, tag, b])`` (``tag`` 1 for the sensing noise, 2 for
the losses), so a period's draw depends only on the scenario's seed, the robot's number
and the period, never on how a backend cuts the run into chunks, and adding a robot
changes no other robot's draws. Eq. 30's Delta comes from ``default_rng([seed, n])``,
another stream.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Periods per block of a random stream (module docstring).
BLOCK = 4096
_SENSING_TAG, _LOSS_TAG = 1, 2


@dataclass(frozen=True)
class SensingSpec:
    """Standard deviations of a robot's measurement noise [m, rad, m/s and rad/s]."""

    position: float = 0.0
    angle: float = 0.0
    rate: float = 0.0

    def __post_init__(self) -> None:
        for name in ("position", "angle", "rate"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"sensing noise {name} must be a finite number >= 0, got {v!r}")

    @property
    def ideal(self) -> bool:
        """No noise at all."""
        return self.position == 0 and self.angle == 0 and self.rate == 0

    def std(self) -> np.ndarray:
        """``(6,)`` the standard deviation of each state entry ``[x, y, theta, xdot, ydot,
        thetadot]``."""
        p, a, r = self.position, self.angle, self.rate
        return np.array([p, p, a, r, r, r], dtype=float)


@dataclass(frozen=True)
class CommunicationSpec:
    """The link into a follower: delay [s] (a whole number of periods), loss probability."""

    delay: float = 0.0
    loss: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.delay) and self.delay >= 0):
            raise ValueError(f"delay must be a finite number >= 0, got {self.delay!r}")
        if not (math.isfinite(self.loss) and 0 <= self.loss < 1):
            raise ValueError(f"loss must be a probability in [0, 1), got {self.loss!r}")

    @property
    def ideal(self) -> bool:
        """No delay and no loss: the follower sees its leader's message of the same period."""
        return self.delay == 0 and self.loss == 0

    def periods(self, period: float) -> int:
        """The delay in controller periods (``delay / period``, which must be whole)."""
        k = self.delay / period
        if abs(k - round(k)) > 1e-9 * max(1.0, k):
            raise ValueError(
                f"delay {self.delay!r} s is not a whole number of controller periods "
                f"of {period!r} s"
            )
        return int(round(k))


@dataclass(frozen=True)
class ActuatorSpec:
    """Input bounds at the plant ``[alpha_max, beta_max]`` [m/s^2, rad/s^2]; inf: none."""

    limit: tuple[float, float] = (math.inf, math.inf)

    def __post_init__(self) -> None:
        if len(self.limit) != 2 or not all(v > 0 and not math.isnan(v) for v in self.limit):
            raise ValueError(f"limit must be two numbers > 0, got {self.limit!r}")

    @property
    def ideal(self) -> bool:
        """No bound."""
        return all(math.isinf(v) for v in self.limit)


def _block(seed: int, number: int, tag: int, b: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), int(number), tag, int(b)])


def _blocks(start: int, count: int) -> range:
    return range(start // BLOCK, (start + count - 1) // BLOCK + 1) if count > 0 else range(0)


def sensing_noise(
    seed: int, robot_ids: Sequence[int], specs: Sequence[SensingSpec], start: int, count: int
) -> np.ndarray:
    """``(count, N, 6)`` the measurement noise of periods ``start .. start + count - 1``
    for every robot (``std * z``, ``z`` standard normal; ``-0.0`` for a robot without
    noise, which adds exactly nothing: ``x + (-0.0) == x`` for every ``x``)."""
    out = np.full((count, len(robot_ids), 6), -0.0)
    for j, (n, spec) in enumerate(zip(robot_ids, specs, strict=True)):
        if spec.ideal:
            continue
        std = spec.std()
        for b in _blocks(start, count):
            z = _block(seed, n, _SENSING_TAG, b).standard_normal((BLOCK, 6))
            lo, hi = max(start, b * BLOCK), min(start + count, (b + 1) * BLOCK)
            e = std * z[lo - b * BLOCK : hi - b * BLOCK]
            out[lo - start : hi - start, j] = np.where(std > 0, e, -0.0)
    return out


def lost_messages(
    seed: int,
    follower_ids: Sequence[int],
    specs: Sequence[CommunicationSpec],
    start: int,
    count: int,
) -> np.ndarray:
    """``(count, F)`` booleans: whether the message sent at period ``start + j`` on the link
    into each follower is lost (never for a link without loss)."""
    out = np.zeros((count, len(follower_ids)), dtype=bool)
    for f, (n, spec) in enumerate(zip(follower_ids, specs, strict=True)):
        if spec.loss == 0:
            continue
        for b in _blocks(start, count):
            u = _block(seed, n, _LOSS_TAG, b).random(BLOCK)
            lo, hi = max(start, b * BLOCK), min(start + count, (b + 1) * BLOCK)
            out[lo - start : hi - start, f] = u[lo - b * BLOCK : hi - b * BLOCK] < spec.loss
    return out


def arrivals(
    seed: int,
    follower_ids: Sequence[int],
    specs: Sequence[CommunicationSpec],
    delays: Sequence[int],
    start: int,
    count: int,
) -> np.ndarray:
    """``(count, F)`` booleans: whether a message reaches each follower at period
    ``start + j``, i.e. the message of period ``start + j - delay`` exists (``>= 0``) and
    was not lost."""
    out = np.zeros((count, len(follower_ids)), dtype=bool)
    for f, k in enumerate(delays):
        first = max(start - k, 0)
        sent_to = start + count - k  # messages of periods first .. sent_to - 1 arrive
        if sent_to <= first:
            continue
        one = lost_messages(seed, follower_ids[f : f + 1], specs[f : f + 1], first, sent_to - first)
        out[first + k - start : sent_to + k - start, f] = ~one[:, 0]
    return out


@dataclass(frozen=True)
class Streams:
    """A run's random streams: every robot's measurement noise, every link's losses, in
    windows of periods (the same numbers whatever the windows)."""

    seed: int
    robot_ids: tuple[int, ...]
    sensing: tuple[SensingSpec, ...]
    follower_ids: tuple[int, ...]
    links: tuple[CommunicationSpec, ...]
    delays: tuple[int, ...]

    @property
    def noisy(self) -> bool:
        """Whether any robot's sensing is noisy."""
        return not all(s.ideal for s in self.sensing)

    @property
    def linked(self) -> bool:
        """Whether any follower's link is not ideal."""
        return not all(c.ideal for c in self.links)

    def noise(self, start: int, count: int) -> np.ndarray:
        """:func:`sensing_noise` of periods ``start .. start + count - 1``, ``(count, N, 6)``."""
        return sensing_noise(self.seed, self.robot_ids, self.sensing, start, count)

    def arrivals(self, start: int, count: int) -> np.ndarray:
        """:func:`arrivals` of periods ``start .. start + count - 1``, ``(count, F)``."""
        return arrivals(self.seed, self.follower_ids, self.links, self.delays, start, count)

    def lost_count(self, count: int) -> np.ndarray:
        """``(count, F)``: messages of each link lost among those of periods ``0 .. n``."""
        lost = lost_messages(self.seed, self.follower_ids, self.links, 0, count)
        return np.cumsum(lost, axis=0, dtype=float)

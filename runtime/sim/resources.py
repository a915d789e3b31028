"""What a run needs before it starts: its periods, its log's memory, its numbers checked.

:func:`check_resources` refuses, in one line, a run whose numbers cannot be run (a
non-finite duration or step, too many plant steps per period, a log larger than the
memory available), before anything is built.
"""

from __future__ import annotations

import math
import os

from runtime.base.errors import FormationError
from runtime.scenario.spec import Scenario
from runtime.team.layout import team_layout
from runtime.team.log import row_counts

#: Most RK4 steps of the plant per controller period (``T / dt``; the plant Function
#: unrolls them).
MAX_SUBSTEPS = 10_000
#: Most controller periods of a run (2**53: every count below is a float exactly).
MAX_PERIODS = float(2**53)


def n_periods_of(scenario: Scenario) -> int:
    """Controller periods of the run: ``duration / T`` rounded, at least one (a count
    beyond any float's integer, e.g. ``--duration 1e308``, is refused in one line)."""
    periods = scenario.duration / scenario.controller_period
    if not math.isfinite(periods) or periods > MAX_PERIODS:
        raise FormationError(
            f"scenario {scenario.name!r}: duration {scenario.duration:g} s is "
            f"{periods:.3g} controller periods of {scenario.controller_period:g} s; "
            f"at most {MAX_PERIODS:.0e}"
        )
    return max(int(round(periods)), 1)


def log_bytes(scenario: Scenario, every: int) -> int:
    """Bytes of the run's log arrays (float64, every ``every``-th period)."""
    n_rows = -(-n_periods_of(scenario) // every)
    lay = team_layout(scenario)
    return 8 * n_rows * sum(row_counts(lay.n_robots, lay.n_followers).values())


def available_memory() -> int:
    """Bytes of memory available now (``MemAvailable``, else the physical memory)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"


def check_resources(scenario: Scenario, every: int) -> None:
    """Refuse, in one line, a run whose numbers cannot be run: a non-finite duration or
    step, more than :data:`MAX_SUBSTEPS` plant steps per period, or a log (and the copy
    the run returns: twice :func:`log_bytes`) larger than the memory available."""
    where = f"scenario {scenario.name!r}"
    for what, value in (
        ("duration", scenario.duration),
        ("dt", scenario.dt),
        ("controller_period", scenario.controller_period),
    ):
        if not 0 < value < math.inf:
            raise FormationError(f"{where}: {what} must be a finite number > 0, got {value}")
    substeps = scenario.controller_period / scenario.dt
    if substeps > MAX_SUBSTEPS:
        raise FormationError(
            f"{where}: dt = {scenario.dt:g} s gives {substeps:.3g} plant steps per controller "
            f"period of {scenario.controller_period:g} s; at most {MAX_SUBSTEPS}"
        )
    need, have = 2 * log_bytes(scenario, every), available_memory()
    if need > have:
        raise FormationError(
            f"{where}: the log of {n_periods_of(scenario)} periods every {every} needs "
            f"{_size(need)} ({need} bytes) of memory, {_size(have)} ({have} bytes) are "
            "available: shorten the duration or keep fewer periods (--log-every)"
        )

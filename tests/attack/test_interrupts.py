"""Ctrl-C returns at once and keeps the log written so far (issue item 19)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.attack._interrupt import interrupt_simulate

#: The issue asks for under 1 s (0.2-0.6 s measured here, with figures on); a loaded
#: 2-core machine gets a margin. Drawing the figures first took 8-16 s.
RETURNS_WITHIN = 3.0


@pytest.mark.timeout(150)
def test_ctrl_c_with_figures_returns_at_once_and_keeps_the_log(tmp_path) -> None:
    out = tmp_path / "run"
    res = interrupt_simulate(out, after=3.0)  # figures on
    assert res.returncode == 130, res.stderr
    assert res.seconds < RETURNS_WITHIN, f"{res.seconds:.1f} s after Ctrl-C"
    with np.load(tmp_path / "run.interrupted" / "log-ra-smc.npz") as log:
        assert log["t"].size > 10 and np.all(np.isfinite(log["l"]))
    assert not out.exists()

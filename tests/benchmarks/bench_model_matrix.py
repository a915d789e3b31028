"""The whole model matrix (tests/tool/test_model_matrix.py, every row), wall time per cell.

``make test`` runs the matrix's default rows; the others (paper copy, no disturbance, no
parameter variation, and any row a new kind of model adds) run here, with
``FORMATION_MATRIX=full``. Raises when a cell fails, so ``make bench`` exits 1.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

MATRIX = Path(__file__).resolve().parents[1] / "tool" / "test_model_matrix.py"
_DURATION = re.compile(r"^\s*([0-9.]+)s call\s+\S+::(\w+)\[([^\]]+)\]", re.M)


def main() -> dict:
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", str(MATRIX), "-p", "no:cacheprovider",
         "--durations=0", "--durations-min=0.5"],
        capture_output=True,
        text=True,
        env={**os.environ, "FORMATION_MATRIX": "full"},
        cwd=MATRIX.parents[2],
    )  # fmt: skip
    seconds = round(time.perf_counter() - start, 1)
    if proc.returncode != 0:
        tail = "\n".join(proc.stdout.splitlines()[-30:])
        raise RuntimeError(f"the model matrix failed:\n{tail}")
    cells: dict[str, dict[str, float]] = {}
    for value, test, row in _DURATION.findall(proc.stdout):
        cells.setdefault(row, {})[test.removeprefix("test_")] = float(value)
    summary = next(  # pytest's counts, e.g. "24 passed" ("in ..." is wall_s)
        (
            re.sub(r" in [0-9.]+s.*", "", ln.strip("= "))
            for ln in proc.stdout.splitlines()
            if re.search(r"\d+ passed", ln)
        ),
        "",
    )
    # pytest lists durations slowest first: sorted, the rows and cells keep one order
    ordered = {row: dict(sorted(cells[row].items())) for row in sorted(cells)}
    return {"wall_s": seconds, "summary": summary, "cells_s": ordered}


if __name__ == "__main__":
    import json

    print(json.dumps(main(), indent=2))

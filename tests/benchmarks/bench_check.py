"""``formation check --model paper`` (the derivation of eq. 7 and the audit), wall time.

Target: under 30 s on the project's 2-core machine. Best of 3 subprocess runs;
also ``--model l-l`` and ``formation generate --check`` (all three models,
regenerated into a temporary folder without compiling).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

REPEAT = 3


def _formation() -> list[str]:
    exe = Path(sys.executable).with_name("formation")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "runtime.cli"]


def _best(args: list[str]) -> float:
    times = []
    for _ in range(REPEAT):
        start = time.perf_counter()
        subprocess.run([*_formation(), *args], check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return round(min(times), 2)


def main() -> dict:
    paper = _best(["check", "--model", "paper", "--json"])
    return {
        "check_paper_s": paper,
        "check_l_l_s": _best(["check", "--model", "l-l", "--json"]),
        "generate_check_s": _best(["generate", "--check"]),
        "targets": {"check --model paper < 30 s": {"value": paper, "met": paper < 30.0}},
    }


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))

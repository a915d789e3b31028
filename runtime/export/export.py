"""``formation export-c`` itself: the follower controller (eq. 4-7, 11-21) as C in a folder.

The scenario gives ``fsmc_default_config`` (eq. 16, 20, 21 gains, eq. 12
memberships); the model, ``relative_state`` (eq. 4-6) and ``G^{-1}`` (eq. 7).
The folder is replaced as a whole, only once complete and, with ``verify``,
once the export's own Makefile built it and its self-test passed.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from runtime.base.atomic_dir import replacing_dir
from runtime.base.errors import FormationError
from runtime.base.paths import display_path
from runtime.ccode.reals import check_real
from runtime.export.build import make
from runtime.export.render import export_files
from runtime.fsmc.defaults import controller_defaults
from runtime.fsmc.layout import struct_sizes
from runtime.fsmc.model import load_model_functions
from runtime.scenario import load_scenario


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_c` wrote."""

    out_dir: Path
    model: str
    scenario: str
    real: str
    files: tuple[str, ...]
    sizes: dict[str, int]
    verified: bool
    selftest_output: str


def export_c(
    out_dir: Path,
    *,
    model: str | None = None,
    scenario: str | Path | None = None,
    real: str = "double",
    verify: bool = True,
    command: str = "formation export-c",
) -> ExportResult:
    """Write the export into ``out_dir`` (replaced as a whole, only when complete).

    ``scenario`` (name or path, default ``line-circle``) gives the defaults of
    ``fsmc_default_config``; ``model`` defaults to the scenario's and must agree
    with it. With ``verify``, the export is built with its own Makefile and its
    self-test run before the folder is swapped in.
    """
    check_real(real)
    sc = load_scenario(scenario if scenario is not None else "line-circle")
    if model is None:
        model = sc.model
    elif scenario is not None and model != sc.model:
        raise FormationError(f"scenario {sc.name!r} is for model {sc.model!r}, not {model!r}")
    _check_out_dir(Path(out_dir))
    fns = load_model_functions(model)
    defaults = controller_defaults(sc)
    files = export_files(fns, defaults, real, command=command)
    output = ""
    with replacing_dir(Path(out_dir)) as tmp:
        for name, text in files.items():
            with open(tmp / name, "w", encoding="utf-8", newline="\n") as handle:
                handle.write(text)
        if verify:
            make(tmp, "selftest", build="build")
            output = _run_selftest(tmp / "build" / "fsmc_selftest")
            shutil.rmtree(tmp / "build")
    sizes = struct_sizes(real, defaults.fuzzy.n_levels)
    return ExportResult(
        Path(out_dir), model, sc.name, real, tuple(sorted(files)), sizes, verify, output
    )


def _check_out_dir(out: Path) -> None:
    """The export replaces ``out`` as a whole: refuse a folder that is not an earlier export."""
    try:
        exists = out.exists()
    except OSError as exc:  # e.g. a file name too long for the file system
        raise FormationError(f"cannot use {display_path(out)}: {exc.strerror}") from None
    if not exists:
        return
    if not out.is_dir():
        raise FormationError(f"{display_path(out)} exists and is not a folder")
    if not any(out.iterdir()):
        return
    header = out / "fsmc_controller.h"
    head = header.read_text(encoding="utf-8", errors="replace")[:400] if header.is_file() else ""
    if "DO NOT EDIT BY HAND" not in head:
        raise FormationError(
            f"{display_path(out)} is not empty and holds no earlier export (it would be "
            "replaced as a whole): choose a new or empty folder"
        )


def _run_selftest(exe: Path) -> str:
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        raise FormationError(f"self-test failed: {(proc.stdout + proc.stderr).strip()[-400:]}")
    return proc.stdout

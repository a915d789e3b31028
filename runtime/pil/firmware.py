"""The processor-in-the-loop firmware: its files, and building them.

:func:`firmware_files` renders ``templates/fsmc_firmware_*.jinja``: the portable
server of the framed protocol (:mod:`runtime.pil.protocol`) with one
``fsmc_controller`` per follower in static RAM, the bare-metal platform of the
Cortex-M4 of QEMU's ``mps2-an386`` (vector table, reset handler enabling the FPU
through CPACR and painting the stack, CMSDK UART0 and timer 0, a HardFault
handler that reports), its linker script, the host twin (the same server on the
host, link on stdio) and ``firmware.mk``. ``formation export-c --target
mps2-an386`` adds them to the export; :func:`built_firmware` builds them, with the
controller of a scenario, for ``formation simulate --backend pil``.

Every part is written here or comes from Debian (``gcc-arm-none-eabi``,
``libnewlib-arm-none-eabi``, ``qemu-system-arm``).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from runtime.base.banner import banner, template_label
from runtime.base.errors import FormationError
from runtime.base.owned_dir import file_sha256
from runtime.base.paths import user_cache_dir
from runtime.base.templating import render
from runtime.ccode.reals import strict_flags
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import ControllerModel, ExportNames
from runtime.fsmc.render import controller_files
from runtime.pil import protocol

#: Targets of ``formation export-c --target``.
TARGETS = ("mps2-an386",)
#: Controllers the firmware holds in RAM (one per follower).
MAX_FOLLOWERS = 32
#: Bytes of the firmware's stack.
STACK_BYTES = 16384
#: Optimisation of the firmware build.
OPT = "-O2"
#: File of the firmware -> (template, banner style).
FIRMWARE_TEMPLATES = {
    "fsmc_pil.h": ("fsmc_firmware_pil.h.jinja", "c"),
    "fsmc_pil.c": ("fsmc_firmware_pil.c.jinja", "c"),
    "fsmc_pil_mps2.c": ("fsmc_firmware_mps2.c.jinja", "c"),
    "fsmc_pil_host.c": ("fsmc_firmware_host.c.jinja", "c"),
    "fsmc_mps2_an386.ld": ("fsmc_firmware_mps2.ld.jinja", "c"),
    "firmware.mk": ("fsmc_firmware.mk.jinja", "hash"),
}
ELF = "build-mps2/fsmc_pil_mps2.elf"
#: The image for QEMU's ``-icount`` (spins instead of sleeping in WFI between bytes).
ELF_ICOUNT = "build-mps2/fsmc_pil_mps2_icount.elf"
HOST = "build-pil-host/fsmc_pil_host"
#: Tools the firmware and its host twin need (Debian: gcc-arm-none-eabi
#: libnewlib-arm-none-eabi qemu-system-arm make gcc).
TOOLS = ("arm-none-eabi-gcc", "qemu-system-arm", "make", "gcc")


def check_target(target: str, real: str) -> None:
    """FormationError unless ``target`` is known and ``real`` suits it (the M4's FPU
    is single precision: float)."""
    if target not in TARGETS:
        raise FormationError(f"unknown target {target!r} (choose from {', '.join(TARGETS)})")
    if real != "float":
        raise FormationError(
            f"--target {target} needs --real float (the Cortex-M4's FPU is single precision)"
        )


def firmware_files(fns: ControllerModel, defaults: ControllerDefaults) -> dict[str, str]:
    """``{file name: text}`` of the firmware alone (the controller's files not included)."""
    source = f"model {fns.model!r} and {defaults.source}"
    context = {
        **protocol.context(),
        "max_followers": MAX_FOLLOWERS,
        "stack_bytes": STACK_BYTES,
        "opt": OPT,
        "sqrt": "sqrtf",
        "strict_flags": " ".join(strict_flags("float")),
        "casadi_source": f"{ExportNames(fns.model).casadi_base}.c",
        "casadi_header": f"{ExportNames(fns.model).casadi_base}.h",
    }
    files = {}
    for name, (template, style) in FIRMWARE_TEMPLATES.items():
        files[name] = render(
            template, banner=banner(style, source, template_label(template)), **context
        )
    return files


@dataclass(frozen=True)
class Firmware:
    """A built firmware: the image for the M4 and the host twin."""

    folder: Path
    elf: Path
    elf_icount: Path
    host: Path


def missing_tools() -> list[str]:
    """The tools of :data:`TOOLS` not on PATH."""
    return [t for t in TOOLS if shutil.which(t) is None]


def built_firmware(fns: ControllerModel, defaults: ControllerDefaults, command: str) -> Firmware:
    """The firmware of this controller, built (``make -f firmware.mk``) or found in the
    cache (``<user cache>/pil/<SHA-256 of the files>``, checked by the SHA-256 of its
    binaries)."""
    missing = missing_tools()
    if missing:
        raise FormationError(
            f"the PIL backend needs {', '.join(missing)} (Debian: gcc-arm-none-eabi "
            "libnewlib-arm-none-eabi qemu-system-arm; 'make toolchains')"
        )
    files = {**controller_files(fns, defaults, "float", command=command)}
    files.update(firmware_files(fns, defaults))
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    for tool in ("arm-none-eabi-gcc", "gcc"):
        h.update(str(shutil.which(tool)).encode() + b"\0")
    folder = user_cache_dir() / "pil" / h.hexdigest()[:24]
    if _entry_sound(folder):
        return Firmware(folder, folder / ELF, folder / ELF_ICOUNT, folder / HOST)
    folder.parent.mkdir(parents=True, exist_ok=True)
    staged = Path(tempfile.mkdtemp(dir=folder.parent, prefix=".build-"))
    try:
        for name, text in files.items():
            (staged / name).write_text(text, encoding="utf-8")
        proc = subprocess.run(
            ["make", "-s", "-C", str(staged), "-f", "firmware.mk", "all", "host"],
            capture_output=True,
            text=True,
            timeout=600,
        )
        if proc.returncode != 0:
            out = (proc.stderr + proc.stdout).strip().splitlines()
            errors = [ln for ln in out if "error" in ln] or out or ["(no output)"]
            raise FormationError(f"building the PIL firmware failed: {errors[0]}")
        built = [p for p in (ELF, ELF_ICOUNT, HOST) if (staged / p).exists()]
        record = {p: file_sha256(staged / p) for p in built}
        (staged / "entry.json").write_text(json.dumps(record, indent=1), encoding="utf-8")
        if folder.exists():
            shutil.rmtree(folder, ignore_errors=True)
        try:
            os.replace(staged, folder)
        except OSError:
            if not _entry_sound(folder):
                raise
    finally:
        if staged.exists():
            shutil.rmtree(staged, ignore_errors=True)
    return Firmware(folder, folder / ELF, folder / ELF_ICOUNT, folder / HOST)


def _entry_sound(folder: Path) -> bool:
    try:
        record = json.loads((folder / "entry.json").read_text(encoding="utf-8"))
        return all(file_sha256(folder / p) == record[p] for p in (ELF, ELF_ICOUNT, HOST))
    except (OSError, ValueError, KeyError, TypeError):
        return False

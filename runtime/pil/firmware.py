"""The processor-in-the-loop firmware: its files, and building them.

:func:`firmware_files` renders ``templates/pil/*.jinja`` for one board of
:mod:`runtime.pil.machines` and one real type: the portable server of the framed
protocol (:mod:`runtime.pil.protocol`) with one ``fsmc_controller`` per follower in
static RAM, the bare-metal platform of the board (vector table, reset handler
enabling the FPU through CPACR where there is one and painting the stack, the UART
of QEMU's first serial port, the instruction counter, a HardFault handler that
reports), its linker script, the host twin (the same server on the host, link on
stdio) and ``firmware.mk`` with the core's ``-mcpu``/``-mfpu``/``-mfloat-abi``.
``formation export-c --target MACHINE`` adds them to the export;
:func:`built_firmware` builds them, with the controller of a scenario, for
``formation simulate --backend pil --target MACHINE``.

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
from runtime.fsmc.struct_sizes import struct_sizes
from runtime.pil import protocol
from runtime.pil.machines import DEFAULT, MACHINES, Machine, machine

#: Targets of ``formation export-c --target`` and ``formation simulate --target``.
TARGETS = tuple(MACHINES)
#: Controllers the firmware holds in RAM (one per follower), where the RAM has room.
MAX_FOLLOWERS = 32
#: Bytes of the firmware's stack.
STACK_BYTES = 16384
#: Optimisation of the firmware build.
OPT = "-O2"
#: File of the firmware -> (template, banner style).
FIRMWARE_TEMPLATES = {
    "fsmc_pil.h": ("pil/firmware_pil.h.jinja", "c"),
    "fsmc_pil.c": ("pil/firmware_pil.c.jinja", "c"),
    "fsmc_pil_board.c": ("pil/firmware_board.c.jinja", "c"),
    "fsmc_pil_host.c": ("pil/firmware_host.c.jinja", "c"),
    "firmware.mk": ("pil/firmware.mk.jinja", "hash"),
}
#: The linker script's template (the file is named after the board).
LINKER_TEMPLATE = "pil/firmware_board.ld.jinja"
HOST = "build-pil-host/fsmc_pil_host"
#: Bytes of RAM kept free beside the controllers, the stack and the server's buffers.
RAM_RESERVE = 8192
#: Tools the firmware and its host twin need (Debian: gcc-arm-none-eabi
#: libnewlib-arm-none-eabi qemu-system-arm make gcc).
TOOLS = ("arm-none-eabi-gcc", "qemu-system-arm", "make", "gcc")


def check_target(target: str, real: str) -> Machine:
    """The board called ``target`` (FormationError unless known) for ``real``."""
    from runtime.ccode.reals import check_real

    check_real(real)
    return machine(target)


def max_followers(
    m: Machine, real: str, n_levels: int, step_in_reals: int = protocol.STEP_IN_REALS
) -> int:
    """Controllers the firmware holds: :data:`MAX_FOLLOWERS`, or fewer where the RAM
    of ``m`` has no room for them (each: ``fsmc_controller`` and its last inputs, of
    ``step_in_reals`` reals; one more for the bench's copy; the stack and
    :data:`RAM_RESERVE` beside)."""
    size = struct_sizes(real, n_levels)["fsmc_controller"]
    per = size + step_in_reals * (8 if real == "double" else 4)
    room = m.ram[1] - STACK_BYTES - RAM_RESERVE - size
    return max(0, min(MAX_FOLLOWERS, room // per))


def firmware_files(
    fns: ControllerModel,
    defaults: ControllerDefaults,
    target: str = DEFAULT,
    real: str = "float",
) -> dict[str, str]:
    """``{file name: text}`` of the firmware alone (the controller's files not included)
    for the board ``target`` and controllers in ``real``."""
    m = check_target(target, real)
    source = f"model {fns.model!r} and {defaults.source}"
    sch = fns.scheme
    layout = protocol.step_layout(sch.n_refs, sch.state_size)
    n_followers = max_followers(m, real, defaults.fuzzy.n_levels, layout.n_reals)
    if n_followers < 1:
        raise FormationError(
            f"--target {target}: one {real} controller does not fit in its "
            f"{m.ram[1] // 1024} KiB of RAM"
        )
    context = {
        **protocol.context(layout),
        "m": m,
        "real": real,
        "real_size": 8 if real == "double" else 4,
        "n_irq": max(32, 32 * (m.rx_irq // 32 + 1)),
        "max_followers": n_followers,
        "stack_bytes": STACK_BYTES,
        "opt": OPT,
        "sqrt": "sqrt" if real == "double" else "sqrtf",
        "strict_flags": " ".join(strict_flags(real)),
        "casadi_source": f"{ExportNames(fns.model).casadi_base}.c",
        "casadi_header": f"{ExportNames(fns.model).casadi_base}.h",
    }
    templates = {**FIRMWARE_TEMPLATES, m.linker_script: (LINKER_TEMPLATE, "c")}
    files = {}
    for name, (template, style) in templates.items():
        files[name] = render(
            template, banner=banner(style, source, template_label(template)), **context
        )
    return files


@dataclass(frozen=True)
class Firmware:
    """A built firmware: the images for a board and the host twin."""

    folder: Path
    elf: Path
    elf_icount: Path
    host: Path
    machine: Machine
    real: str = "float"

    @property
    def real_format(self) -> str:
        """The struct format of the frames' reals (``f`` or ``d``)."""
        return "d" if self.real == "double" else "f"


def missing_tools() -> list[str]:
    """The tools of :data:`TOOLS` not on PATH."""
    return [t for t in TOOLS if shutil.which(t) is None]


def built_firmware(
    fns: ControllerModel,
    defaults: ControllerDefaults,
    command: str,
    target: str = DEFAULT,
    real: str = "float",
) -> Firmware:
    """The firmware of this controller for board ``target`` in ``real``, built
    (``make -f firmware.mk``) or found in the cache (``<user cache>/pil/<SHA-256 of the
    files>``, checked by the SHA-256 of its binaries)."""
    missing = missing_tools()
    if missing:
        raise FormationError(
            f"the PIL backend needs {', '.join(missing)} (Debian: gcc-arm-none-eabi "
            "libnewlib-arm-none-eabi qemu-system-arm; 'make toolchains')"
        )
    m = check_target(target, real)
    files = {**controller_files(fns, defaults, real, command=command)}
    files.update(firmware_files(fns, defaults, target, real))
    binaries = (m.elf, m.elf_icount, HOST)
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    for tool in ("arm-none-eabi-gcc", "gcc"):
        h.update(str(shutil.which(tool)).encode() + b"\0")
    folder = user_cache_dir() / "pil" / h.hexdigest()[:24]
    if _entry_sound(folder, binaries):
        return _firmware(folder, m, real)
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
        built = [p for p in binaries if (staged / p).exists()]
        record = {p: file_sha256(staged / p) for p in built}
        (staged / "entry.json").write_text(json.dumps(record, indent=1), encoding="utf-8")
        if folder.exists():
            shutil.rmtree(folder, ignore_errors=True)
        try:
            os.replace(staged, folder)
        except OSError:
            if not _entry_sound(folder, binaries):
                raise
    finally:
        if staged.exists():
            shutil.rmtree(staged, ignore_errors=True)
    return _firmware(folder, m, real)


def _firmware(folder: Path, m: Machine, real: str) -> Firmware:
    return Firmware(folder, folder / m.elf, folder / m.elf_icount, folder / HOST, m, real)


def _entry_sound(folder: Path, binaries: tuple[str, ...]) -> bool:
    try:
        record = json.loads((folder / "entry.json").read_text(encoding="utf-8"))
        return all(file_sha256(folder / p) == record[p] for p in binaries)
    except (OSError, ValueError, KeyError, TypeError):
        return False

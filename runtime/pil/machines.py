"""The emulated boards of the processor-in-the-loop firmware: core, compiler flags, memory map.

Each :class:`Machine` is one of QEMU 7.2's ``qemu-system-arm -M`` boards, described
as QEMU's sources model it (``hw/arm/mps2.c``: AN385, AN386, AN500;
``hw/arm/mps2-tz.c`` and ``hw/arm/armsse.c``: AN505 on the IoTKit, AN547 on the
SSE-300; ``hw/arm/stm32f405_soc.c`` and ``hw/arm/netduinoplus2.c``):

- the core and the ``-mcpu``/``-mfpu``/``-mfloat-abi`` of arm-none-eabi-gcc for it
  (soft-float where there is no FPU; a double controller on a single-precision FPU
  computes its doubles in libgcc's software routines);
- where the image goes: the code region (vector table first, at the address the
  core boots from: ``0x0``, or the AN505's secure ``init-svtor`` ``0x10000000``) and
  the RAM region (data, the controllers, the stack);
- the link: the first serial port QEMU puts on stdio (a CMSDK APB UART, or the
  STM32's USART1) and its receive interrupt;
- the counter read around ``fsmc_step``: the CMSDK APB timer 0 of the MPS2 boards
  (25 MHz), or the core's SysTick on the processor clock, free running (24 bits,
  extended in software); at QEMU's ``-icount shift=0`` (one instruction per
  nanosecond) it counts one tick per ``1e9 / counter_hz`` instructions;
- a typical clock of a part with that core, for the share of a period (QEMU counts
  instructions, not cycles: :mod:`runtime.pil.cost`).

The TrustZone boards (AN505, AN547) run the firmware in the Secure state they reset
into, with the SAU off (everything Secure) and the peripherals at their Secure
aliases; the PPCs and MPCs reset to Secure access, so no set-up is needed.
"""

from __future__ import annotations

from dataclasses import dataclass

from runtime.base.errors import FormationError

KIB = 1024
MIB = 1024 * KIB


@dataclass(frozen=True)
class Machine:
    """One QEMU board and how the firmware is built and linked for it."""

    name: str
    core: str
    fpu: str
    cflags: str
    code: tuple[int, int]
    ram: tuple[int, int]
    uart: str
    uart_base: int
    rx_irq: int
    counter: str
    counter_hz: int
    clock_mhz: int
    part: str
    source: str

    @property
    def ident(self) -> str:
        """The name as a C and file-name token (``mps2_an386``)."""
        return self.name.replace("-", "_")

    @property
    def has_fpu(self) -> bool:
        return self.fpu != "none"

    @property
    def double_fpu(self) -> bool:
        """Whether the FPU computes doubles (else libgcc's soft-float routines do)."""
        return "double" in self.fpu

    @property
    def insns_per_tick(self) -> float:
        """Instructions per counter tick at ``-icount shift=0``."""
        return 1e9 / self.counter_hz

    @property
    def build_dir(self) -> str:
        return f"build-{self.name}"

    @property
    def elf(self) -> str:
        """The image that sleeps in WFI between bytes."""
        return f"{self.build_dir}/fsmc_pil.elf"

    @property
    def elf_icount(self) -> str:
        """The image for ``-icount`` (polls the link, every interrupt off)."""
        return f"{self.build_dir}/fsmc_pil_icount.elf"

    @property
    def linker_script(self) -> str:
        return f"fsmc_{self.ident}.ld"


_M4 = "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard"

MACHINES: dict[str, Machine] = {
    m.name: m
    for m in (
        Machine(
            name="mps2-an385",
            core="Cortex-M3",
            fpu="none",
            cflags="-mcpu=cortex-m3 -mthumb -mfloat-abi=soft",
            code=(0x00000000, 4 * MIB),
            ram=(0x20000000, 4 * MIB),
            uart="cmsdk",
            uart_base=0x40004000,
            rx_irq=0,
            counter="cmsdk-timer",
            counter_hz=25_000_000,
            clock_mhz=72,
            part="STM32F103 (72 MHz)",
            source="hw/arm/mps2.c: ZBT SSRAM1 4 MiB at 0x0, SSRAM2/3 4 MiB at 0x20000000, "
            "UART0 0x40004000 (RX IRQ 0), timer 0 0x40000000, SYSCLK 25 MHz",
        ),
        Machine(
            name="mps2-an386",
            core="Cortex-M4",
            fpu="single precision (FPv4-SP)",
            cflags=_M4,
            code=(0x00000000, 4 * MIB),
            ram=(0x20000000, 4 * MIB),
            uart="cmsdk",
            uart_base=0x40004000,
            rx_irq=0,
            counter="cmsdk-timer",
            counter_hz=25_000_000,
            clock_mhz=168,
            part="STM32F407 (168 MHz)",
            source="hw/arm/mps2.c: as the AN385, with a Cortex-M4",
        ),
        Machine(
            name="mps2-an500",
            core="Cortex-M7",
            fpu="double precision (FPv5-D16)",
            cflags="-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard",
            code=(0x00000000, 4 * MIB),
            ram=(0x20000000, 4 * MIB),
            uart="cmsdk",
            uart_base=0x40004000,
            rx_irq=0,
            counter="cmsdk-timer",
            counter_hz=25_000_000,
            clock_mhz=216,
            part="STM32F767 (216 MHz)",
            source="hw/arm/mps2.c: the AN385's SSRAMs and UART0, with a Cortex-M7 "
            "(PSRAM at 0x60000000, unused)",
        ),
        Machine(
            name="mps2-an505",
            core="Cortex-M33",
            fpu="single precision (FPv5-SP)",
            cflags="-mcpu=cortex-m33 -mthumb -mfpu=fpv5-sp-d16 -mfloat-abi=hard",
            code=(0x10000000, 4 * MIB),
            ram=(0x38000000, 4 * MIB),
            uart="cmsdk",
            uart_base=0x50200000,
            rx_irq=32,
            counter="systick",
            counter_hz=20_000_000,
            clock_mhz=110,
            part="STM32L552 (110 MHz)",
            source="hw/arm/mps2-tz.c: SSRAM-0 4 MiB at 0x0 (Secure alias 0x10000000, "
            "init-svtor), SSRAM-1/2 4 MiB at 0x28000000 (Secure 0x38000000), UART0 "
            "0x40200000 (Secure 0x50200000, RX IRQ 32), SYSCLK 20 MHz",
        ),
        Machine(
            name="mps3-an547",
            core="Cortex-M55",
            fpu="half, single and double precision, Helium (MVE)",
            cflags="-mcpu=cortex-m55 -mthumb -mfloat-abi=hard",
            code=(0x00000000, 512 * KIB),
            ram=(0x20000000, 512 * KIB),
            uart="cmsdk",
            uart_base=0x59303000,
            rx_irq=33,
            counter="systick",
            counter_hz=32_000_000,
            clock_mhz=400,
            part="Alif Ensemble E7, high-performance M55 (400 MHz)",
            source="hw/arm/mps2-tz.c, hw/arm/armsse.c: SSE-300 ITCM 512 KiB at 0x0 "
            "(init-svtor 0), DTCM 512 KiB at 0x20000000, UART0 0x49303000 (Secure "
            "0x59303000, RX IRQ 33), SYSCLK 32 MHz",
        ),
        Machine(
            name="netduinoplus2",
            core="Cortex-M4 (STM32F405)",
            fpu="single precision (FPv4-SP)",
            cflags=_M4,
            code=(0x08000000, 1 * MIB),
            ram=(0x20000000, 128 * KIB),
            uart="stm32",
            uart_base=0x40011000,
            rx_irq=37,
            counter="systick",
            counter_hz=168_000_000,
            clock_mhz=168,
            part="STM32F405 (168 MHz)",
            source="hw/arm/stm32f405_soc.c: flash 1 MiB at 0x08000000 (aliased at 0x0), "
            "SRAM 128 KiB at 0x20000000, USART1 0x40011000 (IRQ 37), SYSCLK 168 MHz",
        ),
    )
}
#: The board of ``--backend pil`` when none is named.
DEFAULT = "mps2-an386"


def machine(name: str) -> Machine:
    """The board called ``name``; a FormationError naming the choices otherwise."""
    try:
        return MACHINES[name]
    except KeyError:
        raise FormationError(
            f"unknown target {name!r} (choose from {', '.join(MACHINES)})"
        ) from None

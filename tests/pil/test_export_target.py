"""``formation export-c --target MACHINE``: the export with its PIL firmware and flags.

- the firmware's files are in the export (the linker script named after the board),
  and the README's firmware part lists them; without ``--target`` they are not;
- the export's CMake toolchain file and Makefile carry the board's core flags
  (soft-float on the Cortex-M3, the double FPU of the M7), in float and in double;
  without ``--target`` the Cortex-M4F's; an unknown target is refused;
- (slow) with verification the export builds its firmware image and host twin, and
  the image boots on QEMU and answers the protocol's hello.
"""

from __future__ import annotations

import pytest

from runtime import export as ex
from runtime.base.errors import FormationError
from runtime.cli import main
from runtime.pil.firmware import FIRMWARE_TEMPLATES
from runtime.pil.machines import MACHINES
from runtime.pil.target import Target, qemu_command

from .conftest import TOOLS, need


def test_the_firmware_is_in_a_target_export(tmp_path):
    res = ex.export_c(tmp_path / "fw", real="float", target="mps2-an386", verify=False)
    names = {*FIRMWARE_TEMPLATES, "fsmc_mps2_an386.ld"}
    assert names <= set(res.files)
    readme = (res.out_dir / "README.md").read_text(encoding="utf-8")
    assert "## Processor-in-the-loop firmware (`mps2-an386`)" in readme
    for name in names:
        assert name in readme or name == "fsmc_pil.c", name
    plain = ex.export_c(tmp_path / "plain", real="float", verify=False)
    assert not names & set(plain.files)
    assert "Processor-in-the-loop firmware" not in (plain.out_dir / "README.md").read_text()
    cmake = (plain.out_dir / "arm-none-eabi.cmake").read_text()
    assert "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard" in cmake


@pytest.mark.parametrize(
    "target, real, flags",
    [
        ("mps2-an385", "double", "-mcpu=cortex-m3 -mthumb -mfloat-abi=soft"),
        ("mps2-an500", "double", "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard"),
        ("netduinoplus2", "float", "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard"),
    ],
)
def test_the_export_builds_for_the_targets_core(tmp_path, target, real, flags):
    res = ex.export_c(tmp_path / "fw", real=real, target=target, verify=False)
    m = MACHINES[target]
    cmake = (res.out_dir / "arm-none-eabi.cmake").read_text()
    makefile = (res.out_dir / "Makefile").read_text()
    firmware_mk = (res.out_dir / "firmware.mk").read_text()
    for text in (cmake, makefile, firmware_mk):
        assert flags in text
    assert f'CMAKE_C_FLAGS_INIT "-Os {flags} -ffunction-sections -fdata-sections"' in cmake
    script = (res.out_dir / m.linker_script).read_text()
    assert f"ORIGIN = 0x{m.code[0]:08X}" in script and f"ORIGIN = 0x{m.ram[0]:08X}" in script
    assert f"-M {target}" in firmware_mk
    header = (res.out_dir / "fsmc_pil.h").read_text()
    assert f"({real}, {8 if real == 'double' else 4} bytes)" in header


def test_an_unknown_target_is_refused(tmp_path, capsys):
    with pytest.raises(FormationError, match="unknown target 'stm32'"):
        ex.export_c(tmp_path / "d", real="float", target="stm32", verify=False)
    with pytest.raises(SystemExit):
        main(["export-c", "--real", "float", "--target", "stm32", "--out", str(tmp_path / "y")])
    assert "invalid choice" in capsys.readouterr().err
    assert not (tmp_path / "y").exists()


def test_a_verified_target_export_boots_on_qemu(tmp_path):
    need(*TOOLS)
    res = ex.export_c(tmp_path / "fw", real="float", target="mps2-an386", verify=True)
    m = MACHINES["mps2-an386"]
    assert res.verified and not (res.out_dir / m.build_dir).exists()
    import subprocess

    subprocess.run(
        ["make", "-s", "-C", str(res.out_dir), "-f", "firmware.mk"], check=True, timeout=300
    )
    with Target(qemu_command(res.out_dir / m.elf, machine=m.name), "the exported firmware") as t:
        info = t.hello()
    assert info["n_rules"] == 625 and info["sizeof_controller"] == res.sizes["fsmc_controller"]

"""``formation export-c --real float --target mps2-an386``: the export with its PIL firmware.

- the firmware's files are in the export, and the README's firmware part lists them;
- without ``--target`` they are not; ``--target`` with ``--real double`` is refused in
  one line (the M4's FPU is single precision), as is an unknown target;
- (slow) with verification the export builds its firmware image and host twin, and
  the image boots on QEMU's mps2-an386 and answers the protocol's hello.
"""

from __future__ import annotations

import pytest

from runtime import export as ex
from runtime.base.errors import FormationError
from runtime.cli import main
from runtime.pil.firmware import FIRMWARE_TEMPLATES
from runtime.pil.target import Target, qemu_command

from .conftest import TOOLS, need


def test_the_firmware_is_in_a_target_export(tmp_path):
    res = ex.export_c(tmp_path / "fw", real="float", target="mps2-an386", verify=False)
    assert set(FIRMWARE_TEMPLATES) <= set(res.files)
    readme = (res.out_dir / "README.md").read_text(encoding="utf-8")
    assert "## Processor-in-the-loop firmware (`mps2-an386`)" in readme
    for name in FIRMWARE_TEMPLATES:
        assert name in readme or name == "fsmc_pil.c", name
    plain = ex.export_c(tmp_path / "plain", real="float", verify=False)
    assert not set(FIRMWARE_TEMPLATES) & set(plain.files)
    assert "Processor-in-the-loop firmware" not in (plain.out_dir / "README.md").read_text()


def test_a_target_needs_float(tmp_path, capsys):
    with pytest.raises(FormationError, match="needs --real float"):
        ex.export_c(tmp_path / "d", real="double", target="mps2-an386", verify=False)
    rc = main(["export-c", "--target", "mps2-an386", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert rc != 0 and "needs --real float" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()
    with pytest.raises(SystemExit):
        main(["export-c", "--real", "float", "--target", "stm32", "--out", str(tmp_path / "y")])
    assert "invalid choice" in capsys.readouterr().err


def test_a_verified_target_export_boots_on_qemu(tmp_path):
    need(*TOOLS)
    res = ex.export_c(tmp_path / "fw", real="float", target="mps2-an386", verify=True)
    assert res.verified and not (res.out_dir / "build-mps2").exists()
    import subprocess

    subprocess.run(["make", "-s", "-C", str(res.out_dir), "-f", "firmware.mk"], check=True)
    elf = res.out_dir / "build-mps2" / "fsmc_pil_mps2.elf"
    with Target(qemu_command(elf), "the exported firmware") as t:
        info = t.hello()
    assert info["n_rules"] == 625 and info["sizeof_controller"] == res.sizes["fsmc_controller"]

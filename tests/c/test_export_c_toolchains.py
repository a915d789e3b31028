"""Cross builds of ``formation export-c``: Cortex-M4F, Linux on ARM under QEMU, CMake.

Each test needs a toolchain that ``make toolchains`` installs (Debian:
gcc-arm-none-eabi libnewlib-arm-none-eabi gcc-arm-linux-gnueabihf
libc6-dev-armhf-cross qemu-user, cmake); without it the test is skipped with
the missing tool named.

- arm-none-eabi-gcc, ``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
  -Os``, float export: the library builds with the strict flags, has no
  ``.data``/``.bss``, calls no double-precision helper (``__aeabi_d*``) nor double
  libm; a bare-metal image of the example links (newlib-nano); the double export
  builds too (software double).
- arm-linux-gnueabihf-gcc, static, run by qemu-arm: the self-test passes, the
  struct sizes are the documented ones, and the float build reproduces the
  golden vectors of the Python runtime within the float tolerance.
- CMake: the host build runs the self-test through ctest; the toolchain file
  cross-builds the library.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from runtime import export as ex
from runtime.scenario.spec import load_scenario

pytestmark = pytest.mark.slow  # cross builds and qemu runs

REALS = ex.REALS
M4 = {"CROSS_COMPILE": "arm-none-eabi-", "CFLAGS": ex.CORTEX_M4_CFLAGS}
ARMHF = {"CROSS_COMPILE": "arm-linux-gnueabihf-", "LDFLAGS": "-static", "RUN": "qemu-arm"}


def need(*tools: str) -> None:
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (see 'make toolchains')")


@pytest.fixture(scope="module")
def exports(tmp_path_factory) -> dict[str, Path]:
    if shutil.which("make") is None:
        pytest.skip("make not installed")
    root = tmp_path_factory.mktemp("cross")
    return {real: ex.export_c(root / real, real=real, verify=False).out_dir for real in REALS}


def nm_symbols(tool: str, path: Path) -> list[tuple[str, str]]:
    out = subprocess.run([tool, str(path)], capture_output=True, text=True, check=True).stdout
    return [(m.group(1), m.group(2)) for m in re.finditer(r"^\S*\s+(\w) (\S+)$", out, re.M)]


def test_cortex_m4_float_library(exports):
    need("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm")
    folder = exports["float"]
    ex.make(folder, "lib", build="build-m4", variables=M4)
    lib = folder / "build-m4" / "libfsmc.a"
    sizes = ex.section_sizes(lib, "arm-none-eabi-size")
    assert set(sizes) == {"fsmc_controller.o", "fsmc_paper_casadi.o"}
    for obj, s in sizes.items():
        assert s["data"] == 0 and s["bss"] == 0, obj
    assert sum(s["text"] for s in sizes.values()) < 16384
    symbols = nm_symbols("arm-none-eabi-nm", lib)
    defined = {name for kind, name in symbols if kind in "TtRr"}
    external = {name for kind, name in symbols if kind == "U"} - defined
    assert not [s for s in external if s.startswith("__aeabi_d")], external  # no soft double
    assert external <= {
        "expf",
        "fabsf",
        "fmodf",
        "ceilf",  # the continuous psi input of the FIS (whole turns)
        "sinf",
        "cosf",
        "sincosf",
        "atan2f",
        "sqrtf",
        "memset",
        "memcpy",
        "memmove",
    }, external


def test_cortex_m4_bare_metal_image(exports):
    need("arm-none-eabi-gcc", "arm-none-eabi-size")
    folder = exports["float"]
    ex.make(
        folder, "example", build="build-m4-elf", variables={**M4, "LDFLAGS": ex.CORTEX_M4_LDFLAGS}
    )
    elf = folder / "build-m4-elf" / "fsmc_example"
    size = ex.section_sizes(elf, "arm-none-eabi-size")[str(elf)]
    assert size["text"] < 32768
    # the two controllers of the example are .bss (static), the library adds none
    assert size["bss"] >= 2 * ex.struct_sizes("float", 5)["fsmc_controller"]


def test_cortex_m4_double_library_builds(exports):
    need("arm-none-eabi-gcc")
    ex.make(exports["double"], "lib", build="build-m4", variables=M4)
    assert (exports["double"] / "build-m4" / "libfsmc.a").is_file()


@pytest.mark.parametrize("real", REALS)
def test_armhf_selftest_under_qemu(exports, real):
    need("arm-linux-gnueabihf-gcc", "qemu-arm")
    folder = exports[real]
    out = ex.make(folder, "check", build="build-armhf", variables=ARMHF, timeout=180)
    assert re.search(r"^selftest: \d+ passed, 0 failed$", out, re.M), out
    sizes = ex.struct_sizes(real, 5)
    assert f"sizeof(fsmc_controller) = {sizes['fsmc_controller']}\n" in out


def test_armhf_float_reproduces_the_golden_vectors(exports):
    need("arm-linux-gnueabihf-gcc", "qemu-arm")
    folder = exports["float"]
    ex.make(folder, "replay", build="build-armhf", variables=ARMHF, timeout=180)
    fns = ex.load_controller_model("paper")
    g = ex.golden_vectors(ex.controller_defaults(load_scenario("line-circle")), fns, 600)
    proc = subprocess.run(
        ["qemu-arm", str(folder / "build-armhf" / "fsmc_replay")],
        input=ex.replay_text(g.inputs.leader, g.inputs.follower, g.inputs.desired),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    out = ex.parse_replay(proc.stdout, 625)
    check = g.check("float")
    assert np.all(out.codes == 0)
    err = np.max(np.abs(out.u[check] - g.u[check]) / (1 + np.abs(g.u[check])))
    assert err <= ex.TOLERANCE["float"]
    assert out.sizeof == ex.struct_sizes("float", 5)["fsmc_controller"]


def test_cmake_host_build_and_ctest(exports, tmp_path):
    need("cmake", "ctest", "gcc")
    build = tmp_path / "host"
    run = lambda *cmd: subprocess.run(cmd, capture_output=True, text=True, timeout=180)  # noqa: E731
    proc = run("cmake", "-S", str(exports["double"]), "-B", str(build))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    proc = run("cmake", "--build", str(build), "-j", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    proc = run("ctest", "--test-dir", str(build), "--output-on-failure")
    assert proc.returncode == 0 and "100% tests passed" in proc.stdout, proc.stdout


def test_cmake_cross_build_with_the_toolchain_file(exports, tmp_path):
    need("cmake", "arm-none-eabi-gcc")
    folder = exports["float"]
    build = tmp_path / "m4"
    run = lambda *cmd: subprocess.run(cmd, capture_output=True, text=True, timeout=180)  # noqa: E731
    proc = run(
        "cmake",
        "-S",
        str(folder),
        "-B",
        str(build),
        f"-DCMAKE_TOOLCHAIN_FILE={folder / 'arm-none-eabi.cmake'}",
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    proc = run("cmake", "--build", str(build))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (build / "libfsmc.a").is_file()
    assert not (build / "fsmc_selftest").exists()  # host tools only on the host

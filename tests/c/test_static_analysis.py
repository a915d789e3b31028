"""MISRA C:2012 (cppcheck's addon) and clang-tidy over the exported library.

``cppcheck --addon=misra`` and ``clang-tidy -checks=-*,bugprone-*,cert-*,clang-analyzer-*``
over ``fsmc_controller.c/.h`` and the model's CasADi C of a float export: their
findings, counted per tool, rule, file and function, are exactly the deviation
record (:data:`runtime.export.deviations.RECORD`) that the export ships as
``DEVIATIONS.md`` and summarises in its README; every recorded rule has its reason.
Skipped, naming the tool, when cppcheck or clang-tidy is not installed.
"""

from __future__ import annotations

import shutil

import pytest

from runtime import export as ex
from runtime.export.analysis import enclosing_functions, findings
from runtime.export.deviations import RECORD, WHY, record_counter


def test_enclosing_functions_of_a_c_file():
    text = "\n".join(
        [
            "#ifdef __cplusplus",
            'extern "C" {',
            "#endif",
            "static int a(int x)",
            "{",
            "  if (x) {",
            "    return 1;",
            "  }",
            "  return 0;",
            "}",
            "int b;",
            "int c(void) { return 2; }",
        ]
    )
    got = enclosing_functions(text)
    assert got[:4] == ["(file scope)"] * 4
    assert got[4:10] == ["a"] * 6
    assert got[10] == "(file scope)" and got[11] == "c"


def test_every_recorded_rule_has_its_reason():
    assert {rule for _, rule, _, _, _ in RECORD} == set(WHY)
    assert all(n > 0 for *_, n in RECORD)


@pytest.fixture(scope="module")
def float_export(tmp_path_factory):
    missing = [t for t in ("cppcheck", "clang-tidy") if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (see 'make toolchains')")
    return ex.export_c(tmp_path_factory.mktemp("sa") / "fsmc", real="float", verify=False)


@pytest.mark.timeout(600)  # cppcheck and clang-tidy over the export: ~2 min beside other work
def test_findings_are_the_deviation_record(float_export):
    folder = float_export.out_dir
    got = findings(folder)
    found = {(f.tool, f.rule, f.file, f.function): n for f, n in got.items()}
    want = dict(record_counter("fsmc_paper_casadi"))
    new = {k: v for k, v in found.items() if want.get(k) != v}
    gone = {k: v for k, v in want.items() if found.get(k) != v}
    assert not new and not gone, (
        f"findings not in the record (fix them or record them in "
        f"runtime/export/deviations.py): {new}; recorded but not found: {gone}"
    )
    assert not [k for k in found if k[1].startswith(("cert-", "clang-analyzer-"))]


def test_the_export_ships_and_lists_the_deviations(float_export):
    folder = float_export.out_dir
    record = (folder / "DEVIATIONS.md").read_text(encoding="utf-8")
    readme = (folder / "README.md").read_text(encoding="utf-8")
    for tool, rule, file, function, n in RECORD:
        row = f"| {tool} | {rule} | `{file.format(casadi='fsmc_paper_casadi')}` | "
        assert row + f"`{function.format(casadi='fsmc_paper_casadi')}` | {n} |" in record
    for rule, why in WHY.items():
        total = sum(n for _, r, _, _, n in RECORD if r == rule)
        assert f"| {rule} | {total} | {why} |" in readme

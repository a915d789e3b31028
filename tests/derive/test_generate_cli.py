"""``formation generate``: the up-to-date check, stale files, --out/--real, determinism, errors.

Everything that writes goes to ``--out`` in a temporary folder, or to a temporary
copy of ``generated/`` (``derive.generate.generated_dir`` monkeypatched), so the
checked-in ``generated/`` is never touched. Each user error must print exactly one
line on stderr, exit non-zero and leave an existing output folder byte-for-byte
as it was.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest
import sympy as sp

import derive.generate
from derive.function_spec import Arg, FunctionSpec, Output
from runtime.base.paths import generated_dir
from runtime.ccode import compiler as c_build
from runtime.cli import main


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (relative path -> bytes)."""
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, f"expected one line on stderr, got:\n{err}"
    assert lines[0].startswith("formation generate: "), lines[0]
    return lines[0]


# --- the up-to-date check ----------------------------------------------------------------


def test_check_passes_on_the_checked_in_tree(capsys: pytest.CaptureFixture[str]) -> None:
    before = snapshot(generated_dir("paper").parent)
    assert main(["generate", "--check"]) == 0
    out = capsys.readouterr()
    assert "up to date" in out.out and out.err == ""
    assert snapshot(generated_dir("paper").parent) == before


def test_a_modified_generated_file_is_reported_stale_with_a_diff(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    tree = tmp_path / "generated"
    shutil.copytree(generated_dir("kinematic"), tree / "kinematic")
    c_file = tree / "kinematic" / "c" / "formation_kinematic.c"
    text = c_file.read_text()
    c_file.write_text(
        text.replace(
            "if (formation_kinematic_casadi_G_inv(", "if (1 + formation_kinematic_casadi_G_inv(", 1
        )
    )
    (tree / "kinematic" / "API.md").unlink()
    (tree / "kinematic" / "casadi" / "leftover.casadi").write_text("old\n")
    monkeypatch.setattr(derive.generate, "generated_dir", lambda model: tree / model)
    # the full tree is checked above; one model (the fastest) keeps this test short
    monkeypatch.setattr(derive.generate, "available_models", lambda: ["kinematic"])

    assert main(["generate", "--check"]) == 1
    captured = capsys.readouterr()
    out = captured.out
    assert "stale: generated/kinematic/c/formation_kinematic.c" in out
    assert "-  if (1 + formation_kinematic_casadi_G_inv(arg, res, iw, w, 0)) return 1;" in out
    assert "+  if (formation_kinematic_casadi_G_inv(arg, res, iw, w, 0)) return 1;" in out
    assert "stale: generated/kinematic/API.md" in out and "missing from generated/" in out
    assert "stale: generated/kinematic/casadi/leftover.casadi" in out
    assert "no longer generated" in out
    err = [line for line in captured.err.splitlines() if line.strip()]
    assert err == [
        "formation generate --check: 3 stale file(s); run `make generate` to update generated/"
    ]


# --- --out DIR --real float ----------------------------------------------------------------


@pytest.fixture(scope="module")
def float_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "paper-float"
    assert main(["generate", "--model", "paper", "--out", str(out), "--real", "float"]) == 0
    return out


def test_out_float_writes_a_complete_folder(float_out: Path) -> None:
    files = snapshot(float_out)
    manifest = json.loads(files.pop("manifest.json"))
    assert sorted(manifest["files"]) == sorted(files)
    for rel, digest in manifest["files"].items():
        assert hashlib.sha256(files[rel]).hexdigest() == digest, rel
    expected = {
        "API.md",
        "REPORT.md",
        "c/CMakeLists.txt",
        "c/Makefile",
        "c/formation_paper.c",
        "c/formation_paper.h",
        "c/formation_paper_casadi.c",
        "c/formation_paper_casadi.h",
        "c/selftest.c",
    } | {
        f"casadi/{n}.casadi"
        for n in (
            "G_inv",
            "formation_accel",
            "formation_terms",
            "relative_state",
            "robot_dynamics",
            "uncertainty_d",
        )
    }
    assert set(files) == expected
    assert sorted(manifest["functions"]) == sorted(
        Path(p).stem for p in expected if p.startswith("casadi/")
    )
    assert b"typedef float formation_real;" in files["c/formation_paper.h"]
    assert b"Real type of the C code: `float`" in files["API.md"]


def test_output_is_byte_identical_across_runs(
    float_out: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    again = tmp_path / "again"
    # without compiling: the C build happens in a separate folder and adds nothing to --out
    assert (
        main(
            ["generate", "--model", "paper", "--out", str(again), "--real", "float", "--no-compile"]
        )
        == 0
    )
    assert snapshot(again) == snapshot(float_out)
    assert f"generated {again}" in capsys.readouterr().out


# --- user errors: one line, non-zero, existing output untouched ----------------------------


@pytest.fixture
def existing(tmp_path: Path) -> Path:
    """An output folder that already holds a generation (a copy of generated/kinematic).

    Only its manifest's files: a folder with other files is refused before any
    derivation (tests/tool/test_output_safety.py).
    """
    out = tmp_path / "existing"
    shutil.copytree(generated_dir("kinematic"), out)
    return out


def _generate_into(out: Path, *extra: str) -> int:
    """Generate into ``out``; the kinematic model unless ``extra`` names one (the fastest)."""
    model = [] if "--model" in extra else ["--model", "kinematic"]
    return main(["generate", *model, "--out", str(out), *extra])


def test_singular_model_is_refused(
    existing: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "singular.toml"
    model.write_text(
        'name = "singular"\nscheme = "l-psi"\norder = 2\n\n[robot]\ncastor_offset = 0\n'
    )
    before = snapshot(existing)
    assert _generate_into(existing, "--model", str(model)) != 0
    line = one_error_line(capsys)
    assert "singular" in line and "det G = 0" in line
    assert snapshot(existing) == before


def test_missing_compiler_is_refused(
    existing: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    before = snapshot(existing)
    assert _generate_into(existing) != 0
    line = one_error_line(capsys)
    assert "C compiler 'gcc' not found on PATH" in line
    assert snapshot(existing) == before


def test_failing_compiler_is_refused(
    existing: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    strict = c_build.model_flags
    monkeypatch.setattr(
        c_build, "model_flags", lambda real: [*strict(real), "-fno-such-option-formation"]
    )
    before = snapshot(existing)
    assert _generate_into(existing, "--real", "float") != 0
    line = one_error_line(capsys)
    assert "compiling the float self-test" in line and "-fno-such-option-formation" in line
    assert snapshot(existing) == before


def test_unconvertible_function_is_refused(
    existing: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real_specs = derive.generate.function_specs
    x = sp.Symbol("x", real=True)

    def with_gamma(model: object, remark4: object) -> list[FunctionSpec]:
        bad = FunctionSpec(
            "gamma_of_x",
            (Arg("x", (x,), "a number"),),
            (Output("y", sp.Matrix([sp.gamma(x)]), "Gamma(x)"),),
            "Not convertible.",
        )
        return [*real_specs(model, remark4), bad]

    monkeypatch.setattr(derive.generate, "function_specs", with_gamma)
    before = snapshot(existing)
    assert _generate_into(existing, "--no-compile") != 0
    line = one_error_line(capsys)
    assert "gamma" in line and "gamma_of_x" in line
    assert snapshot(existing) == before


def test_unknown_model_is_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["generate", "--model", "no-such-model", "--out", str(tmp_path / "x")]) != 0
    assert "unknown model 'no-such-model'" in one_error_line(capsys)
    assert not (tmp_path / "x").exists()

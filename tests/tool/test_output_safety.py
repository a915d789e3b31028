"""Output folders: the tool replaces only folders it owns, all at once, one writer at a time.

Every command that writes a folder (generate, export-c, simulate, reproduce)
records what it wrote in a manifest (sha256 of every file). A folder that holds
anything else — a user's files, an edited file, a folder the tool did not make —
is refused in one line naming those files, unless ``--force``. A run writes into
a private sibling and swaps it in only when complete, so an interrupted or
failed run leaves the older folder byte-identical; a second run into the same
folder is refused while the first holds the lock; an unusable ``--out`` is
refused before anything is computed.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import derive.generate
import runtime.results.write
from runtime import cli
from runtime.base import owned_dir
from runtime.base.paths import GENERATED_DIR, REPO_ROOT, generated_dir

FORMATION = [sys.executable, "-m", "runtime.cli"]
QUICK = ["--duration", "0.2", "--no-figures", "--backend", "python"]
HAVE_CC = shutil.which("gcc") is not None and shutil.which("make") is not None


def tree(root: Path) -> dict[str, str]:
    """Every entry under ``root``: relative path -> sha256 of a file, or 'dir'."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        out[rel] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def siblings(folder: Path) -> list[str]:
    """Names next to ``folder`` (temporary, old and lock files must not be left there)."""
    return sorted(p.name for p in folder.parent.iterdir())


def one_error(capsys: pytest.CaptureFixture[str], command: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one line on stderr, got:\n{err}"
    assert lines[0].startswith(f"formation {command}: error: "), lines[0]
    return lines[0]


def manifest_matches(folder: Path) -> None:
    """The folder's manifest lists exactly its files, with their hashes."""
    doc = json.loads((folder / owned_dir.MANIFEST_NAME).read_text())
    assert doc["tool"]["name"] == "formation-smc"
    files = {k: v for k, v in tree(folder).items() if v != "dir"}
    del files[owned_dir.MANIFEST_NAME]
    assert doc["files"] == files


def simulate(out: Path, *extra: str) -> int:
    return cli.main(["simulate", "line-circle", *QUICK, "--out", str(out), *extra])


def user_folder(root: Path) -> Path:
    root.mkdir(parents=True)
    (root / "thesis.tex").write_text("\\documentclass{article}\n")
    (root / "src").mkdir()
    (root / "src" / "main.c").write_text("int main(void) { return 0; }\n")
    return root


# --- 1. generate replaces only its own folder -----------------------------------------------


def test_generate_refuses_a_folder_it_did_not_write(tmp_path, capsys) -> None:
    mine = user_folder(tmp_path / "thesis")
    before = tree(mine)
    start = time.perf_counter()
    assert cli.main(["generate", "--model", "kinematic", "--no-compile", "--out", str(mine)]) == 2
    line = one_error(capsys, "generate")
    assert "thesis.tex" in line and "src/main.c" in line and "--force" in line
    assert tree(mine) == before
    assert time.perf_counter() - start < 2.0  # refused before deriving anything


def test_generate_force_replaces_and_then_owns_the_folder(tmp_path, capsys) -> None:
    mine = user_folder(tmp_path / "m")
    args = ["generate", "--model", "kinematic", "--no-compile", "--out", str(mine)]
    assert cli.main([*args, "--force"]) == 0
    assert not (mine / "thesis.tex").exists() and (mine / "manifest.json").is_file()
    doc = json.loads((mine / "manifest.json").read_text())
    assert doc["tool"]["name"] == "formation-smc"
    assert doc["command"] == "formation generate --model kinematic"
    # its own, unchanged folder is replaced without --force; an edited one is refused
    assert cli.main(args) == 0
    api = mine / "API.md"
    api.write_text(api.read_text() + "my note\n")
    capsys.readouterr()
    assert cli.main(args) == 2
    assert "edited: API.md" in one_error(capsys, "generate")


def test_generate_check_reports_orphan_folders_and_honours_model(
    tmp_path, monkeypatch, capsys
) -> None:
    root = tmp_path / "generated"
    shutil.copytree(generated_dir("kinematic"), root / "kinematic")
    (root / "retired").mkdir()
    (root / "retired" / "API.md").write_text("old\n")
    monkeypatch.setattr(derive.generate, "generated_dir", lambda name: root / name)
    built = []
    real_build = derive.generate.build_model_artifacts
    monkeypatch.setattr(
        derive.generate,
        "build_model_artifacts",
        lambda spec, *a, **k: built.append(spec.name) or real_build(spec, *a, **k),
    )
    monkeypatch.setattr(derive.generate, "available_models", lambda: ["kinematic"])
    assert cli.main(["generate", "--check"]) == 1
    out = capsys.readouterr().out
    assert "generated/retired/" in out and "no model file" in out
    assert "kinematic" not in out
    built.clear()
    assert cli.main(["generate", "--check", "--model", "kinematic"]) == 0
    assert built == ["kinematic"]
    assert "up to date" in capsys.readouterr().out


# --- 2. export-c: ownership from the manifest, never from a header ------------------------------


def test_export_refuses_firmware_with_a_copied_header(tmp_path, capsys) -> None:
    export = tmp_path / "export"
    assert cli.main(["export-c", "--out", str(export), "--no-verify"]) == 0
    fw = tmp_path / "firmware"
    fw.mkdir()
    (fw / "main.c").write_text("int main(void) { return 0; }\n")
    (fw / "hal.c").write_text("void hal_init(void) {}\n")
    shutil.copy(export / "fsmc_controller.h", fw / "fsmc_controller.h")
    before = tree(fw)
    capsys.readouterr()
    assert cli.main(["export-c", "--out", str(fw), "--no-verify"]) == 2
    line = one_error(capsys, "export-c")
    assert "fsmc_controller.h" in line and "hal.c" in line and "main.c" in line
    assert tree(fw) == before


def test_export_refuses_files_added_to_an_earlier_export(tmp_path, capsys) -> None:
    export = tmp_path / "export"
    args = ["export-c", "--out", str(export), "--no-verify"]
    assert cli.main(args) == 0
    manifest_matches(export)
    assert cli.main(args) == 0  # an untouched earlier export is replaced
    (export / "my_glue.c").write_text("/* mine */\n")
    (export / "build").mkdir()
    before = tree(export)
    capsys.readouterr()
    assert cli.main(args) == 2
    line = one_error(capsys, "export-c")
    assert "my_glue.c" in line and "build/" in line and "2 in all" in line
    assert tree(export) == before
    assert cli.main([*args, "--force"]) == 0
    assert not (export / "my_glue.c").exists() and not (export / "build").exists()
    manifest_matches(export)


def test_export_unusable_parent_is_one_line(tmp_path, capsys) -> None:
    (tmp_path / "file").write_text("x")
    assert cli.main(["export-c", "--out", str(tmp_path / "file" / "sub"), "--no-verify"]) == 2
    assert "file" in one_error(capsys, "export-c")


def test_export_header_sniffing_is_gone() -> None:
    source = (REPO_ROOT / "runtime" / "export" / "export.py").read_text()
    assert "DO NOT EDIT" not in source


# --- 3. simulate / reproduce: atomic, one writer, only this run's files --------------------------


def test_simulate_writes_a_manifest_and_only_this_runs_files(tmp_path) -> None:
    out = tmp_path / "run"
    assert simulate(out) == 0
    manifest_matches(out)
    assert {p.name for p in out.glob("log-*.npz")} == {
        "log-ra-smc.npz",
        "log-smc.npz",
        "log-ra-smc-sat.npz",
        "log-ra-smc-ff.npz",
    }
    assert simulate(out, "--controller", "smc") == 0
    assert sorted(p.name for p in out.iterdir()) == [
        owned_dir.MANIFEST_NAME,
        "log-smc.npz",
        "metrics.json",
    ]
    manifest_matches(out)
    assert siblings(out) == ["run"]


def test_simulate_interrupted_while_writing_leaves_the_old_folder(tmp_path, monkeypatch) -> None:
    out = tmp_path / "run"
    assert simulate(out) == 0
    before = tree(out)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runtime.results.write, "scenario_metrics", interrupted)  # after the logs
    assert (
        cli.main(
            ["simulate", "line-circle", "--duration", "0.3", "--no-figures", "--out", str(out)]
        )
        == 130
    )  # other logs than the old folder's
    assert tree(out) == before
    assert siblings(out) == ["run"]


def test_simulate_sigint_leaves_the_old_folder(tmp_path) -> None:
    out = tmp_path / "run"
    assert simulate(out) == 0
    before = tree(out)
    proc = subprocess.Popen(
        [*FORMATION, "simulate", "line-circle", "--duration", "300", "--out", str(out)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 30
    while not any(p.name.startswith(".run.new-") for p in tmp_path.iterdir()):
        assert time.time() < deadline and proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    time.sleep(0.3)
    assert proc.poll() is None  # still simulating 300 s
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert tree(out) == before
    # the periods run are kept beside it, in a folder of their own
    assert siblings(out) == ["run", "run.interrupted"]
    manifest_matches(tmp_path / "run.interrupted")
    assert "interrupted" in err and "run.interrupted" in err


def test_concurrent_simulate_runs_end_consistent(tmp_path) -> None:
    out = tmp_path / "run"
    cmd = [*FORMATION, "simulate", "line-circle", *QUICK, "--out", str(out)]
    procs = [
        subprocess.Popen(
            cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for _ in range(2)
    ]
    results = [(p.wait(timeout=120), p.communicate()[1]) for p in procs]
    assert sorted(rc for rc, _ in results) in ([0, 0], [0, 2]), results
    for rc, err in results:
        if rc == 2:
            lines = err.strip().splitlines()
            assert len(lines) == 1 and "another formation command is writing" in lines[0], err
    manifest_matches(out)
    assert siblings(out) == ["run"]


def test_a_held_lock_refuses_a_second_writer_in_one_line(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    with owned_dir.owned_dir(out, command="test"):
        assert simulate(out) == 2
        assert "another formation command is writing" in one_error(capsys, "simulate")
    assert [p.name for p in out.iterdir()] == [owned_dir.MANIFEST_NAME]  # the holder's only


@pytest.mark.slow  # three reproductions (~2 min); the simulate tests above cover the same swap
def test_reproduce_failure_leaves_the_old_folder(tmp_path, monkeypatch, capsys) -> None:
    import runtime.cli.reproduce as rep

    out = tmp_path / "results"
    user_folder(out)
    assert cli.main(["reproduce", "--duration", "0.2", "--out", str(out)]) == 2
    line = one_error(capsys, "reproduce")
    assert "thesis.tex" in line and "src/main.c" in line
    shutil.rmtree(out)
    assert cli.main(["reproduce", "--duration", "0.2", "--out", str(out)]) == 0
    manifest_matches(out)
    before = tree(out)

    def failing(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(rep, "build_report", failing)
    with pytest.raises(OSError):
        cli.main(["reproduce", "--duration", "0.2", "--out", str(out)])
    assert tree(out) == before
    assert siblings(out) == ["results"]


# --- 4. unusable --out is refused before computing ----------------------------------------------


def test_simulate_out_under_a_file_fails_before_computing(tmp_path) -> None:
    (tmp_path / "some_file").write_text("x")
    start = time.perf_counter()
    proc = subprocess.run(
        [*FORMATION, "simulate", "line-circle", "--duration", "60", "--out", "some_file/sub"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    seconds = time.perf_counter() - start
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "some_file" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert seconds < 3.0  # the 60 s simulation (three controllers) takes over 10 s


def test_reproduce_and_generate_out_under_a_file(tmp_path, capsys) -> None:
    (tmp_path / "some_file").write_text("x")
    bad = str(tmp_path / "some_file" / "sub")
    assert cli.main(["reproduce", "--out", bad]) == 2
    assert "some_file" in one_error(capsys, "reproduce")
    start = time.perf_counter()
    assert cli.main(["generate", "--model", "kinematic", "--no-compile", "--out", bad]) == 2
    assert "some_file" in one_error(capsys, "generate")
    assert time.perf_counter() - start < 2.0


@pytest.mark.parametrize("where", [".", ".."])
def test_out_dot_and_dotdot_are_one_line(where, tmp_path, monkeypatch, capsys) -> None:
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    assert simulate(Path(where)) == 2
    assert "current folder" in one_error(capsys, "simulate")
    assert cli.main(["export-c", "--out", where, "--no-verify"]) == 2
    assert "current folder" in one_error(capsys, "export-c")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b"]


def test_simulate_refuses_generated(capsys) -> None:
    before = tree(GENERATED_DIR)
    for target in (GENERATED_DIR / "paper", GENERATED_DIR / "my-run"):
        assert simulate(target) == 2
        assert "generated/" in one_error(capsys, "simulate")
    assert tree(GENERATED_DIR) == before


def test_symlinked_out_is_followed(tmp_path, capsys) -> None:
    real = tmp_path / "real"
    assert simulate(real) == 0
    link = tmp_path / "link"
    link.symlink_to(real)
    assert simulate(link, "--controller", "smc") == 0
    assert link.is_symlink() and link.resolve() == real
    assert (real / "log-smc.npz").exists() and not (real / "log-ra-smc.npz").exists()
    manifest_matches(real)
    foreign = user_folder(tmp_path / "thesis")
    link2 = tmp_path / "link2"
    link2.symlink_to(foreign)
    capsys.readouterr()
    assert simulate(link2) == 2
    assert "thesis.tex" in one_error(capsys, "simulate")


# --- the mechanism itself -----------------------------------------------------------------------


def test_empty_or_missing_folder_is_fine_and_edits_are_named(tmp_path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with owned_dir.owned_dir(empty, command="t") as tmp:
        (tmp / "a.txt").write_text("a")
        (tmp / "sub").mkdir()
        (tmp / "sub" / "b.txt").write_text("b")
    manifest_matches(empty)
    (empty / "sub" / "b.txt").write_text("changed")
    for i in range(7):
        (empty / f"x{i}.dat").write_text("x")
    with pytest.raises(owned_dir.FormationError) as err:
        with owned_dir.owned_dir(empty, command="t"):
            pass
    msg = str(err.value)
    assert "\n" not in msg and "edited: sub/b.txt" in msg and "8 in all" in msg
    assert "x0.dat" in msg and "x6.dat" not in msg  # the first few only
    with owned_dir.owned_dir(tmp_path / "new" / "deep", command="t") as tmp:
        (tmp / "c.txt").write_text("c")
    manifest_matches(tmp_path / "new" / "deep")


def test_a_run_into_a_subfolder_of_an_owned_folder_keeps_the_parent_owned(tmp_path) -> None:
    results = tmp_path / "results"
    with owned_dir.owned_dir(results, command="t") as tmp:
        (tmp / "line-circle").mkdir()
        (tmp / "line-circle" / "old.txt").write_text("old")
        (tmp / "report.md").write_text("r")
    assert simulate(results / "line-circle") == 0  # owned through the parent's manifest
    with owned_dir.owned_dir(results, command="t") as tmp:  # the sub-folder's own manifest
        (tmp / "report.md").write_text("r2")
    assert (results / "report.md").read_text() == "r2"


def test_failure_restores_when_the_swap_fails(tmp_path, monkeypatch) -> None:
    out = tmp_path / "out"
    with owned_dir.owned_dir(out, command="t") as tmp:
        (tmp / "a.txt").write_text("a")
    before = tree(out)
    real_replace = os.replace
    calls = []

    def second_fails(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:
            raise OSError(5, "I/O error")
        real_replace(src, dst)

    monkeypatch.setattr(owned_dir.os, "replace", second_fails)
    with pytest.raises(OSError):
        with owned_dir.owned_dir(out, command="t") as tmp:
            (tmp / "a.txt").write_text("b")
    assert tree(out) == before
    assert siblings(out) == ["out"]

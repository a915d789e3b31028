"""Models by name or by path (runtime/model/reference.py): shipped names, model files and their
content-keyed cache, generated folders, and the advice of every refusal.

The builder here copies ``generated/paper/`` and records the model file it was given
(no derivation): what is tested is the resolution, the cache's key, verification,
rebuild and locking. The real builder (the derivation) runs in
tests/tool/test_model_matrix.py.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import shutil
import time
from pathlib import Path

import pytest

from runtime.base.errors import FormationError
from runtime.base.paths import GENERATED_DIR, MODELS_DIR
from runtime.export.export import selftest_failures
from runtime.model.reference import ENTRY, cache_entry, entry_problem, resolve_model
from runtime.scenario.spec import load_scenario

PAPER_TEXT = (MODELS_DIR / "paper.toml").read_text(encoding="utf-8")


def copy_builder(calls: Path, delay: float = 0.0):
    """A builder that writes generated/paper's files as the folder of ``model_file`` (its
    manifest names that file's SHA-256) and leaves one file per call in ``calls``."""

    def build(model_file: Path, out: Path) -> None:
        calls.mkdir(parents=True, exist_ok=True)
        (calls / f"{os.getpid()}-{time.monotonic_ns()}").write_text(str(model_file))
        time.sleep(delay)
        shutil.copytree(GENERATED_DIR / "paper", out)
        doc = json.loads((out / "manifest.json").read_text())
        doc["model"]["source_sha256"] = hashlib.sha256(model_file.read_bytes()).hexdigest()
        (out / "manifest.json").write_text(json.dumps(doc))

    return build


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    root = tmp_path / "cache"
    monkeypatch.setenv("FORMATION_CACHE", str(root))
    return root


def user_model(folder: Path, offset: str = "0.1", name: str = "castor01") -> Path:
    path = folder / f"{name}.toml"
    text = PAPER_TEXT.replace('name = "paper"', f'name = "{name}"')
    path.write_text(text.replace('castor_offset = "r"', f"castor_offset = {offset}"))
    return path


def test_a_shipped_name_is_its_generated_folder():
    ref = resolve_model("paper")
    assert (ref.name, ref.kind, ref.folder) == ("paper", "shipped", GENERATED_DIR / "paper")
    assert ref.label == "paper"


def test_a_byte_for_byte_copy_of_a_shipped_file_is_the_shipped_model(tmp_path, cache):
    copy = tmp_path / "mine.toml"
    copy.write_text(PAPER_TEXT)
    ref = resolve_model(copy, build=copy_builder(tmp_path / "calls"))
    assert (ref.kind, ref.folder) == ("shipped", GENERATED_DIR / "paper")
    assert not (tmp_path / "calls").exists() and not cache.exists()


def test_a_model_file_is_generated_once_into_its_cache_entry(tmp_path, cache, capsys):
    path = user_model(tmp_path)
    build = copy_builder(tmp_path / "calls")
    ref = resolve_model(path, build=build)
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "generating model file" in err[0] and str(ref.folder) in err[0]
    assert ref.kind == "file" and ref.source == path and ref.name == "castor01"
    assert ref.folder.parent == cache / "models" and ref.folder == cache_entry(path.read_bytes())
    record = json.loads((ref.folder / ENTRY).read_text())
    assert record["source_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    again = resolve_model(path, build=build)
    assert again == ref and capsys.readouterr().err == ""
    assert len(list((tmp_path / "calls").iterdir())) == 1
    # a relative path is taken from base_dir, and finds the same entry
    assert resolve_model(path.name, tmp_path, build=build).folder == ref.folder
    # another content, another entry
    other = resolve_model(user_model(tmp_path, "0.2"), build=build)
    assert other.folder != ref.folder and len(list((tmp_path / "calls").iterdir())) == 2


@pytest.mark.parametrize(
    "damage, problem",
    [
        (lambda f: (f / "casadi" / "G_inv.casadi").write_text("x"), "differs from its manifest"),
        (lambda f: (f / ENTRY).unlink(), "half-built"),
        (lambda f: (f / "manifest.json").write_text("{"), "no readable manifest.json"),
        (lambda f: (f / ENTRY).write_text('{"key": "other"}'), "another model's"),
    ],
)
def test_a_broken_entry_is_rebuilt_with_one_line(tmp_path, cache, capsys, damage, problem):
    path = user_model(tmp_path)
    build = copy_builder(tmp_path / "calls")
    ref = resolve_model(path, build=build)
    capsys.readouterr()
    damage(ref.folder)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    assert problem in str(entry_problem(ref.folder, digest))
    assert resolve_model(path, build=build) == ref
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and problem in err[0] and "rebuilding it" in err[0]
    assert entry_problem(ref.folder, digest) is None
    assert len(list((tmp_path / "calls").iterdir())) == 2
    assert [p.name for p in cache.joinpath("models").iterdir() if ".build-" in p.name] == []


def test_without_a_builder_a_missing_entry_says_how_to_generate_it(tmp_path, cache):
    path = user_model(tmp_path)
    with pytest.raises(FormationError) as err:
        resolve_model(path)
    assert "formation generate --model" in str(err.value) and "--out DIR" in str(err.value)
    assert "--model DIR" in str(err.value)


def _resolve_in_child(path: str, calls: str, queue) -> None:
    ref = resolve_model(Path(path), build=copy_builder(Path(calls), delay=0.5))
    queue.put(str(ref.folder))


def test_two_first_uses_at_once_build_one_entry(tmp_path, cache):
    path = user_model(tmp_path)
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_resolve_in_child, args=(str(path), str(tmp_path / "calls"), queue))
        for _ in range(2)
    ]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
    assert [p.exitcode for p in procs] == [0, 0]
    folders = {queue.get(timeout=5), queue.get(timeout=5)}
    assert len(folders) == 1
    assert len(list((tmp_path / "calls").iterdir())) == 1  # the second waited and reused it
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    assert entry_problem(Path(folders.pop()), digest) is None


def test_a_generated_folder_is_used_in_place_once_its_manifest_vouches_for_it(tmp_path):
    folder = tmp_path / "out"
    shutil.copytree(GENERATED_DIR / "paper-damped", folder)
    ref = resolve_model(str(folder))
    assert (ref.name, ref.kind, ref.folder) == ("paper-damped", "folder", folder)
    (folder / "casadi" / "G_inv.casadi").write_text("edited")
    with pytest.raises(FormationError, match=r"holds casadi/G_inv.casadi, which differs"):
        resolve_model(str(folder))
    with pytest.raises(FormationError, match="no generated model folder"):
        resolve_model(str(tmp_path))


def test_an_unknown_name_gives_advice_that_names_the_forms(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FormationError) as err:
        resolve_model("castor01")
    text = str(err.value)
    assert "unknown model 'castor01'" in text and "paper" in text
    assert "--model ./my-model.toml" in text and "relative to the scenario file" in text
    assert "formation generate --model castor01`" not in text  # advice that would fail
    with pytest.raises(FormationError, match="not found"):
        resolve_model("./nowhere.toml")


def test_a_model_file_without_a_name_is_refused_naming_the_key(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('scheme = "l-psi"\n')
    with pytest.raises(FormationError, match=r"m.toml: key 'name'"):
        resolve_model(path, build=copy_builder(tmp_path / "calls"))


def test_a_scenario_model_path_is_taken_from_the_scenario_file(tmp_path):
    (tmp_path / "sub").mkdir()
    text = (Path(__file__).parents[2] / "runtime/scenarios/line-circle.toml").read_text()
    sc_path = tmp_path / "sub" / "s.toml"
    sc_path.write_text(text.replace('model = "paper"', 'model = "../m.toml"'))
    assert 'model = "../m.toml"' in sc_path.read_text()
    assert load_scenario(sc_path).model == str((tmp_path / "m.toml").resolve())
    sc_path.write_text(text.replace('model = "paper"', 'model = "paper-damped"'))
    assert load_scenario(sc_path).model == "paper-damped"


def test_a_failing_self_test_is_reported_check_by_check():
    output = "\n".join(
        [
            "fsmc selftest: double, model castor01, scenario line-circle",
            "  coincident, same velocity: got 0 (FSMC_OK), expected 5 (FSMC_ERR_TOO_CLOSE)",
            "FAIL coincident, same velocity",
            "FAIL u unchanged on an error",
            "  l = r / 2: got 0 (FSMC_OK), expected 5 (FSMC_ERR_TOO_CLOSE)",
            "FAIL l = r / 2",
            "selftest: 236 passed, 3 failed",
        ]
    )
    assert selftest_failures(output) == (
        "236 passed, 3 failed: coincident, same velocity: got 0 (FSMC_OK), expected 5 "
        "(FSMC_ERR_TOO_CLOSE); u unchanged on an error; l = r / 2: got 0 (FSMC_OK), "
        "expected 5 (FSMC_ERR_TOO_CLOSE)"
    )


def test_generate_of_a_model_file_of_its_own_name_fills_its_cache_entry(
    tmp_path, cache, capsys, monkeypatch
):
    """The first advice of the name-clash refusal, followed: renamed, the file is generated
    into the cache entry --model FILE uses, not into generated/."""
    from runtime.cli import main, models

    monkeypatch.setattr(models, "build_into", copy_builder(tmp_path / "calls"))
    path = user_model(tmp_path, name="castor-renamed")
    assert main(["generate", "--model", str(path)]) == 0
    out = capsys.readouterr().out
    entry = cache_entry(path.read_bytes())
    assert f"into the cache {entry}" in out and f"--model {path}" in out
    assert main(["generate", "--model", str(path)]) == 0
    assert "is up to date in the cache" in capsys.readouterr().out
    assert not (GENERATED_DIR / "castor-renamed").exists()
    assert len(list((tmp_path / "calls").iterdir())) == 1
    assert main(["generate", "--model", str(path), "--real", "float"]) == 2
    assert "give --out DIR" in capsys.readouterr().err


LIGHT = """
import json, sys
from runtime.cli import main
rc = main(["simulate", "line-circle", "--model", sys.argv[1], "--controller", "ra-smc",
           "--duration", "0.1", "--no-figures", "--out", sys.argv[2]])
print(json.dumps({"rc": rc, "sympy": "sympy" in sys.modules, "derive": "derive" in sys.modules}))
"""


def test_a_cache_hit_loads_neither_sympy_nor_the_derivation(tmp_path, cache):
    import subprocess
    import sys

    path = user_model(tmp_path)
    resolve_model(path, build=copy_builder(tmp_path / "calls"))
    proc = subprocess.run(
        [sys.executable, "-c", LIGHT, str(path), str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "FORMATION_CACHE": str(cache)},
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.splitlines()[-1]) == {"rc": 0, "sympy": False, "derive": False}
    assert "generating" not in proc.stderr


def test_a_lock_held_too_long_is_an_error_not_a_hang(tmp_path, monkeypatch):
    """Another holder of a model entry's lock: the wait ends after LOCK_SECONDS."""
    import fcntl

    from runtime.model import reference

    monkeypatch.setattr(reference, "LOCK_SECONDS", 0.3)
    path = tmp_path / ".key.lock"
    with open(path, "a") as other:
        fcntl.flock(other, fcntl.LOCK_EX)
        start = time.monotonic()
        with pytest.raises(FormationError, match="has held .*key.lock for 0.3 s"):
            with reference._locked(path):
                pass
        assert 0.3 <= time.monotonic() - start < 5
    with reference._locked(path):  # released: taken at once
        pass

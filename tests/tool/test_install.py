"""The installed product: the wheel is complete and every command runs from it.

``pip wheel`` builds the wheel from this checkout, pip installs it into a temporary venv
(reusing this venv's third-party packages through a ``.pth`` file, so no network), and
every sub-command runs once from a temporary working folder with that venv's
``formation``: the templates, the shipped generated models, the model files and the
scenarios must come from the installed package (``runtime/base/paths.py``), the outputs
must land where asked, user data in ``$FORMATION_DATA`` and nothing in site-packages.
The in-process tests check the same lookups in this checkout.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import time
import tomllib
import zipfile
from pathlib import Path

import pytest

from runtime.base import paths
from runtime.base.errors import FormationError
from runtime.base.key_sources import INSTALLED
from runtime.sim.csim import generator_sources

ROOT = Path(__file__).resolve().parents[2]


def _git_files(*folders: str) -> list[str]:
    try:
        out = subprocess.run(
            ["git", "ls-files", *folders], cwd=ROOT, check=True, capture_output=True, text=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return out.split()


def test_every_package_of_the_source_tree_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    on_disk = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("derive", "runtime")
        for p in (ROOT / top).rglob("__init__.py")
    }
    mapped = config["package-dir"]
    assert mapped == {"runtime.templates": "templates", "runtime.generated": "generated"}
    assert set(config["packages"]) == on_disk | set(mapped)
    assert all((ROOT / folder).is_dir() for folder in mapped.values())


def test_a_checkout_reads_the_repository_top_level_folders():
    assert not paths.INSTALLED
    assert paths.TEMPLATES_DIR == ROOT / "templates"
    assert paths.GENERATED_DIR == ROOT / "generated"
    assert paths.MODELS_DIR == ROOT / "derive" / "models"
    assert paths.SCENARIOS_DIR == ROOT / "runtime" / "scenarios"
    assert paths.display_path(ROOT / "generated" / "paper" / "casadi") == "generated/paper/casadi"
    assert paths.display_path(paths.MODELS_DIR / "paper.toml") == "derive/models/paper.toml"
    assert paths.display_path(ROOT / "results" / "x") == "results/x"
    assert paths.display_path("/nowhere/x") == "/nowhere/x"
    assert paths.generate_target("paper") == ROOT / "generated" / "paper"


def test_every_source_of_the_c_backend_cache_key_exists():
    found = generator_sources()
    assert all(p.is_file() and p.is_relative_to(ROOT) for p in found)
    labels = {INSTALLED.label(p) for p in found}
    assert {"runtime/sim/csim.py", "templates/csim/driver.c.jinja"} <= labels
    assert paths.project_files("templates/csim/driver.c.jinja") == [
        ROOT / "templates" / "csim/driver.c.jinja"
    ]
    with pytest.raises(ValueError):
        paths.project_files("tests/*.py")


def test_user_models_are_read_and_written_in_the_user_data_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("FORMATION_DATA", str(tmp_path / "data"))
    assert paths.user_data_dir() == tmp_path / "data"
    monkeypatch.delenv("FORMATION_DATA")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert paths.user_data_dir() == tmp_path / "xdg" / "formation-smc"
    monkeypatch.setenv("FORMATION_DATA", str(tmp_path / "data"))
    # a shipped model is read from the package even when the user folder has one
    (tmp_path / "data" / "generated" / "paper").mkdir(parents=True)
    assert paths.model_dir("paper") == ROOT / "generated" / "paper"
    assert paths.model_dir("mine") == ROOT / "generated" / "mine"  # neither: the shipped path
    (tmp_path / "data" / "generated" / "mine").mkdir()
    assert paths.model_dir("mine") == tmp_path / "data" / "generated" / "mine"
    monkeypatch.setattr(paths, "INSTALLED", True)
    assert paths.generate_target("mine") == tmp_path / "data" / "generated" / "mine"
    with pytest.raises(FormationError, match="--out"):
        paths.generate_target("paper")


# --- the wheel, installed ---------------------------------------------------------------


def _files(root: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def _digests(python: Path, cwd: Path, env: dict[str, str]) -> dict:
    """What the installed package hashes into the C backend's cache key, and its folders."""
    script = (
        "import hashlib, json, runtime, derive\n"
        "from runtime.base import paths\n"
        "from runtime.base.key_sources import INSTALLED\n"
        "from runtime.sim.csim import generator_sources\n"
        "print(json.dumps({'installed': paths.INSTALLED, 'runtime': runtime.__file__,\n"
        "  'derive': derive.__file__, 'templates': str(paths.TEMPLATES_DIR),\n"
        "  'sources': [[INSTALLED.label(p), hashlib.sha256(p.read_bytes()).hexdigest()]\n"
        "              for p in generator_sources()]}))\n"
    )
    out = subprocess.run(
        [str(python), "-c", script], cwd=cwd, env=env, check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out)


#: What building the wheel printed (the ``installed`` fixture).
BUILD_OUTPUT: list[str] = []


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv python, its site-packages, the wheel) of this checkout, pip-installed."""
    tmp = tmp_path_factory.mktemp("wheel")
    env = {**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    start = time.perf_counter()
    # from a copy without build products: setuptools would reuse a stale build/ folder
    source = tmp / "source"
    products = shutil.ignore_patterns(
        ".git",
        ".venv",
        "build",
        "out",
        "*.egg-info",
        "__pycache__",
        ".*_cache",
        ".hypothesis",
    )

    def ignore(folder: str, names: list[str]) -> set[str]:
        # results/ at the top is a run's output; runtime/results/ is a package
        top = {"results"} & set(names) if Path(folder) == ROOT else set()
        return set(products(folder, names)) | top

    shutil.copytree(ROOT, source, ignore=ignore)
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp / "dist"),
            str(source),
        ],
        check=True,
        env=env,
        capture_output=True,
        text=True,
    )
    BUILD_OUTPUT.append(build.stdout + build.stderr)
    (wheel,) = (tmp / "dist").glob("formation_smc-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        check=True,
        env=env,
        capture_output=True,
    )
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    # this venv's third-party packages (NumPy, CasADi, ...), after the installed ones
    (site / "_test_venv.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    print(f"wheel built and installed in {time.perf_counter() - start:.1f} s")
    return python, site, wheel


def test_building_the_wheel_prints_no_setuptools_warning(installed):
    """No deprecated license table, no data folder taken for an undeclared package."""
    (output,) = BUILD_OUTPUT
    assert "Successfully built formation-smc" in output or "Saved " in output, output[-2000:]
    for word in ("Warning", "deprecated", "absent from the `packages`"):
        assert word not in output, output[-4000:]


@pytest.mark.timeout(600)  # its fixture builds and installs the wheel
def test_the_wheel_holds_the_templates_the_generated_models_and_the_data(installed):
    _, _, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {f"runtime/{f}" for f in _git_files("templates", "generated")}
    expected |= set(_git_files("derive/models", "runtime/scenarios"))
    assert expected <= names, sorted(expected - names)[:10]
    assert not [n for n in names if n.endswith((".so", ".o", ".pyc"))]
    assert "runtime/templates/derive/REPORT.md.jinja" in names
    assert "runtime/generated/paper/casadi/G_inv.casadi" in names


@pytest.mark.timeout(600)  # every command from the wheel, in subprocesses
def test_every_command_runs_from_the_installed_wheel_in_any_folder(installed, tmp_path):
    python, site, _ = installed
    formation = python.parent / "formation"
    work = tmp_path / "work"
    work.mkdir()
    data = tmp_path / "data"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env |= {
        "FORMATION_CACHE": str(tmp_path / "cache"),
        "FORMATION_DATA": str(data),
        "MPLBACKEND": "Agg",
    }
    info = _digests(python, work, env)
    assert info["installed"] is True
    assert Path(info["runtime"]).is_relative_to(site), info
    assert Path(info["derive"]).is_relative_to(site), info
    assert Path(info["templates"]).is_relative_to(site / "runtime"), info
    # the cache key hashes the installed copies of the same sources, byte for byte
    here = [
        [INSTALLED.label(p), hashlib.sha256(p.read_bytes()).hexdigest()]
        for p in generator_sources()
    ]
    assert info["sources"] == here

    mine = tmp_path / "mine.toml"
    mine.write_text(
        (paths.MODELS_DIR / "paper.toml").read_text().replace('name = "paper"', 'name = "mine"', 1)
    )
    before = _files(site)
    commands = {
        "check": ["check"],
        "generate": ["generate", "--model", "paper", "--out", "X"],
        "generate-user": ["generate", "--model", str(mine), "--no-compile"],
        "generate-shipped": ["generate", "--model", "paper"],
        "simulate": [
            "simulate",
            "line-circle",
            "--duration",
            "0.2",
            "--bag",
            "--out",
            "Y",
        ],  # the figures drawn from the wheel: reproduce below skips them
        "simulate-c": [
            "simulate",
            "line-circle",
            "--duration",
            "0.2",
            "--no-figures",
            "--backend",
            "c",
            "--out",
            "Yc",
        ],
        "export-c": ["export-c", "--out", "Z"],
        "export-fmu": ["export-fmu", "--fmi", "3", "--out", "F"],
        "export-py": ["export-py", "--model", "kinematic", "--out", "P"],
        "export-robotarium": ["export-robotarium", "robotarium-line-circle", "--out", "R"],
        "animate": [
            "animate",
            "line-circle",
            "--duration",
            "0.2",
            "--max-frames",
            "5",
            "--out",
            "A.gif",
        ],  # fmt: skip
        # its 28 figures are tests/runtime/test_reproduce.py's; simulate draws from the wheel
        "reproduce": ["reproduce", "--duration", "0.2", "--no-figures", "--out", "W"],
    }
    running = {
        name: subprocess.Popen(
            [str(formation), *args],
            cwd=work,
            env=env,
            text=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for name, args in commands.items()
    }
    done = {name: (p.wait(timeout=600), *p.communicate()) for name, p in running.items()}
    failed = {
        n: err[-2000:] for n, (rc, _, err) in done.items() if rc != 0 and n != "generate-shipped"
    }
    assert not failed, failed
    assert (work / "A.gif").read_bytes()[:6] == b"GIF89a"  # formation animate, ffmpeg-free
    assert (work / "F" / "fsmc_paper.fmu").is_file() and (work / "Y" / "run-smc.mcap").is_file()

    # the shipped models are the installed package's: one line, exit 2, a hint to --out
    rc, _, err = done["generate-shipped"]
    assert rc == 2
    assert err.strip().count("\n") == 0 and "--out" in err, err
    assert err.startswith(
        "formation generate: error: generated/paper is part of the installed package"
    )

    assert (work / "X" / "manifest.json").is_file()
    assert (work / "X" / "REPORT.md").read_text() == (
        paths.GENERATED_DIR / "paper" / "REPORT.md"
    ).read_text()
    # a model file of the user's is generated into the content-keyed cache, not site-packages
    assert list((tmp_path / "cache" / "models").glob("*/casadi/G_inv.casadi"))
    for out in ("Y", "Yc"):
        assert {p.name for p in (work / out).iterdir()} >= {"metrics.json", "log-smc.npz"}
    assert (work / "Y" / "line-circle_formation_states.png").is_file()
    assert (work / "W" / "report.html").is_file() and not list((work / "W").rglob("*.png"))
    assert (work / "Z" / "fsmc_controller.c").is_file()
    assert (work / "P" / "fsmc_kinematic.py").is_file()
    assert {p.name for p in (work / "R").iterdir()} >= {"main.py", "formation_loop.py"}
    assert (work / "W" / "report.md").is_file()
    assert (work / "W" / "line-circle" / "metrics.json").is_file()
    assert list((tmp_path / "cache").iterdir()), "the C backend caches in $FORMATION_CACHE"

    # the simulator finds the user's model file by its path (the same equations as paper)
    scenario = tmp_path / "line-circle-mine.toml"
    scenario.write_text(
        (paths.SCENARIOS_DIR / "line-circle.toml")
        .read_text()
        .replace('model = "paper"', f'model = "{mine}"', 1)
    )
    run = subprocess.run(
        [
            str(formation),
            "simulate",
            str(scenario),
            "--duration",
            "0.2",
            "--no-figures",
            "--controller",
            "ra-smc",
            "--json",
            "--out",
            "M",
        ],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr

    def ra_smc(out: str) -> list[dict]:
        rows = json.loads((work / out / "metrics.json").read_text())["metrics"]
        return [row for row in rows if row["controller"] == "ra-smc"]

    assert ra_smc("M") and ra_smc("M") == ra_smc("Y")
    assert _files(site) == before, "a command wrote into the installed package"
    shutil.rmtree(work)

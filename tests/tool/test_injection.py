"""Names and paths cannot inject anything into the generated Makefiles, CMake, C or Markdown.

Names are validated whole (a trailing newline is no name); a model file whose file
name is not plain is refused by ``formation generate``; every other name or path that
reaches generated text is escaped for its language (one comment line that cannot be
closed or continued, one Markdown code span). The payloads below would ``touch`` a
sentinel file if ``make`` or ``cmake`` ever ran them: they hold newlines, ``$(...)``,
``$(shell ...)``, backquotes, both quotes, a Make rule and ``*/``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from derive import generate as generate_module
from derive.model_file import MODELS_DIR, parse_model
from runtime.base.banner import banner, comment_text, markdown_code, markdown_text
from runtime.base.errors import FormationError
from runtime.cli import main
from runtime.scenario.spec import SCENARIO_DIR

#: Directory and file name parts: each line a Make rule or command if it escaped.
EVIL_DIR = "d\n$(shell touch SENT-dir)\nall:;touch SENT-dir-rule *"  # + "/": a C comment's end
EVIL_FILE = (
    "f\n$(shell touch SENT-file)\nall:;touch SENT-rule `touch SENT-bq` $(touch SENT-sub) \"'"
)
HAVE_MAKE = shutil.which("make") is not None and shutil.which("gcc") is not None
HAVE_CMAKE = shutil.which("cmake") is not None


def _evil_path(tmp_path: Path, text: str) -> Path:
    folder = tmp_path / EVIL_DIR
    folder.mkdir()
    path = folder / (EVIL_FILE + ".toml")
    path.write_text(text)
    assert "*/" in str(path) and "\n" in path.name
    return path


def _sentinels(tmp_path: Path) -> list[Path]:
    return sorted(tmp_path.rglob("SENT*"))


def _builds(folder: Path, tmp_path: Path, targets: tuple[str, ...] = ()) -> None:
    """``make -n``, ``make`` and CMake (configure and build) in ``folder``; none runs a
    payload."""
    if HAVE_MAKE:
        dry = subprocess.run(
            ["make", "-n", *targets], cwd=folder, capture_output=True, text=True, timeout=300
        )
        assert dry.returncode == 0, dry.stderr
        assert "SENT" not in dry.stdout
        real = subprocess.run(
            ["make", *targets], cwd=folder, capture_output=True, text=True, timeout=300
        )
        assert real.returncode == 0, real.stderr
    if HAVE_CMAKE:
        build = tmp_path / "cmake-build"
        conf = subprocess.run(
            ["cmake", "-S", str(folder), "-B", str(build)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert conf.returncode == 0, conf.stderr
        made = subprocess.run(
            ["cmake", "--build", str(build)], capture_output=True, text=True, timeout=300
        )
        assert made.returncode == 0, made.stderr
    assert _sentinels(tmp_path) == []


# ------------------------------------------------------------------ the escapers


@pytest.mark.parametrize(
    "text",
    [EVIL_FILE, EVIL_DIR + "/" + EVIL_FILE, "a */ b", "x\\", "end -->", "tab\there\r\x00\u2028"],
)
def test_banners_stay_comments(text):
    for style in ("c", "hash", "markdown"):
        out = banner(style, text, text)
        lines = out.splitlines()
        assert len(lines) == (3 if style == "hash" else 4), out
        if style == "hash":
            assert all(ln.startswith("# ") and not ln.endswith("\\") for ln in lines)
        elif style == "c":
            assert out.count("*/") == 1 and out.rstrip().endswith("*/")
        else:
            assert out.count("-->") == 1 and out.rstrip().endswith("-->")
            assert "--" not in out.rstrip()[:-3].replace("<!--", "", 1)


@pytest.mark.skipif(not shutil.which("gcc"), reason="needs gcc")
def test_a_c_banner_compiles_as_one_comment(tmp_path):
    src = tmp_path / "b.c"
    src.write_text(
        banner("c", EVIL_DIR + "/" + EVIL_FILE + " */ int injected;", "t")
        + "int only(void) { return 0; }\n"
    )
    res = subprocess.run(
        ["gcc", "-std=c99", "-pedantic", "-Werror", "-c", str(src), "-o", str(tmp_path / "b.o")],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    nm = subprocess.run(["nm", str(tmp_path / "b.o")], capture_output=True, text=True)
    assert "only" in nm.stdout and "injected" not in nm.stdout


def test_escapers_leave_plain_text_alone_and_keep_the_rest_readable():
    plain = "model 'paper' (paper.toml) and scenario 'line-circle'"
    assert comment_text(plain, "c") == comment_text(plain, "hash") == plain
    assert comment_text(plain, "markdown") == plain
    assert markdown_code("formation export-c --out DIR") == "`formation export-c --out DIR`"
    assert comment_text("a\nb */", "c") == "a\\nb *\\/"
    assert markdown_code("a ``b`` `c`\nd") == "```a ``b`` `c`\\nd```"
    assert markdown_code("`x`") == "`` `x` ``"
    assert markdown_text("*x* <b>\n") == "\\*x\\* \\<b\\>\\n"


def test_a_name_with_a_trailing_newline_is_no_model_name():
    text = (MODELS_DIR / "paper.toml").read_text()
    assert 'name = "paper"' in text
    with pytest.raises(FormationError, match="key 'name'"):
        parse_model(text.replace('name = "paper"', 'name = "paper\\n"'), "x.toml")


def test_regexes_validating_names_match_whole_strings():
    """No name-validating regex of the tree ends in ``$`` (which accepts a final newline)."""
    root = Path(__file__).resolve().parents[2]
    offenders = []
    for path in [*root.glob("runtime/**/*.py"), *root.glob("derive/**/*.py")]:
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if re.search(r"re\.compile\(r?\"[^\"]*\$\"", line):
                offenders.append(f"{path.relative_to(root)}:{n}")
    assert offenders == []


# ----------------------------------------------------------------------- generate


def test_generate_refuses_a_model_file_with_such_a_name(tmp_path, capsys):
    path = _evil_path(tmp_path, (MODELS_DIR / "paper.toml").read_text())
    out = tmp_path / "out"
    rc = main(["generate", "--model", str(path), "--out", str(out), "--no-compile"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "model file name" in err, err
    assert "\\n$(shell touch SENT-file)" in err  # the name, escaped, on the one line
    assert not out.exists() and _sentinels(tmp_path) == []


@pytest.mark.skipif(not HAVE_MAKE, reason="needs make and gcc")
def test_generated_builds_stay_inert_even_for_such_a_name(tmp_path, monkeypatch):
    """Past the refusal (the escaping on its own): the banners of every generated file
    hold the name escaped, and make / cmake run nothing of it."""
    monkeypatch.setattr(generate_module, "_FILE_NAME", re.compile(r".*", re.S), raising=False)
    path = _evil_path(tmp_path, (MODELS_DIR / "paper.toml").read_text())
    out = tmp_path / "out"
    assert main(["generate", "--model", str(path), "--out", str(out), "--no-compile"]) == 0
    makefile = (out / "c" / "Makefile").read_text()
    assert "$(shell touch SENT-file)" in makefile.splitlines()[0]  # in the comment line
    assert all(ln.startswith("#") for ln in makefile.splitlines()[:3])
    for name in ("API.md", "REPORT.md"):
        assert "\nall:;" not in (out / name).read_text()
    _builds(out / "c", tmp_path, ("all", "check"))


# ----------------------------------------------------------------------- export-c


@pytest.mark.skipif(not HAVE_MAKE, reason="needs make and gcc")
def test_export_c_escapes_a_scenario_path_with_such_characters(tmp_path, capsys):
    path = _evil_path(tmp_path, (SCENARIO_DIR / "line-circle.toml").read_text())
    out = tmp_path / "out"
    rc = main(["export-c", "--scenario", str(path), "--out", str(out)])  # builds and self-tests
    err = capsys.readouterr().err
    assert rc == 0, err
    assert _sentinels(tmp_path) == []
    readme = (out / "README.md").read_text()
    made = [ln for ln in readme.splitlines() if ln.startswith("Made by ")]
    assert len(made) == 1 and "touch SENT-bq" in made[0] and made[0].endswith("re-export instead.")
    span = re.fullmatch(r"Made by (`+)(.*?)\1; do not edit.*", made[0])
    assert span is not None and "`" * len(span.group(1)) not in span.group(2)
    for name in ("Makefile", "CMakeLists.txt", "fsmc_controller.c", "fsmc_selftest_data.h"):
        text = (out / name).read_text()
        assert "SENT" not in text.replace("SENTINEL", ""), name
    _builds(out, tmp_path)


def test_export_c_refuses_such_a_file_name_as_the_scenario_name(tmp_path, capsys):
    text = (SCENARIO_DIR / "line-circle.toml").read_text().replace('name = "line-circle"\n', "")
    path = _evil_path(tmp_path, text)
    rc = main(["export-c", "--scenario", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "no 'name' key" in err, err
    assert not (tmp_path / "out").exists() and _sentinels(tmp_path) == []

"""The top-level command line: ``formation --version``, and a misspelt option of a
sub-command answered with that sub-command's usage and the option it was likely meant
to be (runtime/cli/__init__.py)."""

from __future__ import annotations

from importlib import metadata

import pytest

from runtime.cli import main


def test_version_prints_the_installed_distributions_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"formation {metadata.version('formation-smc')}"


@pytest.mark.parametrize(
    ("argv", "usage", "meant"),
    [
        (["simulate", "line-circle", "--controler", "smc"], "formation simulate", "--controller"),
        (["export-c", "--out", "x", "--modle", "paper"], "formation export-c", "--model"),
        (["check", "--model", "paper", "--jsn"], "formation check", "--json"),
    ],
)
def test_a_misspelt_option_gets_the_sub_commands_usage_and_a_suggestion(capsys, argv, usage, meant):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: {usage} ")
    assert f"(did you mean {meant}?)" in err


def test_an_unknown_top_level_option_gets_the_top_level_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--bogus"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: formation [-h] [--version]") and "--bogus" in err

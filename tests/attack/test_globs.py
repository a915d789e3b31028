"""Staging and backup names are matched literally, and only those this tool made are
ever touched (issue item 2)."""

from __future__ import annotations

import pytest

from runtime.base.owned_dir import owned_dir


def _run(out, text="new") -> None:
    with owned_dir(out, command="formation test") as staging:
        (staging / "result.txt").write_text(text)


@pytest.mark.parametrize("pattern", ["r?s", "r*s", "r[a-z]s"])
def test_glob_characters_in_out_touch_no_sibling(tmp_path, pattern) -> None:
    lookalikes = [tmp_path / f".rXs.{kind}-123-deadbeef" for kind in ("new", "old")]
    for folder in lookalikes:
        folder.mkdir()
        (folder / "mine.txt").write_text("the user's")
    _run(tmp_path / pattern)
    for folder in lookalikes:
        assert (folder / "mine.txt").read_text() == "the user's"
    assert (tmp_path / pattern / "result.txt").read_text() == "new"


def test_a_users_lookalike_backup_is_never_renamed_in(tmp_path) -> None:
    """No output folder, and a folder of the user's named like the tool's backup: it is
    neither renamed to the output folder nor removed."""
    mine = tmp_path / ".run.old-4242-0123abcd"
    mine.mkdir()
    (mine / "thesis.tex").write_text("chapter 1")
    _run(tmp_path / "run")
    assert (mine / "thesis.tex").read_text() == "chapter 1"
    assert not (tmp_path / "run" / "thesis.tex").exists()


def test_a_killed_runs_own_siblings_are_still_recovered(tmp_path) -> None:
    """The siblings a killed run journalled are removed, its backup renamed back."""
    out = tmp_path / "run"
    _run(out, "first")
    old = tmp_path / ".run.old-999999-00aa00aa"
    new = tmp_path / ".run.new-999999-11bb11bb"
    out.rename(old)  # killed between the two renames of the swap
    new.mkdir()
    (tmp_path / ".run.lock").write_text(f'{{"siblings": ["{new.name}", "{old.name}"]}}')
    _run(out, "second")
    assert (out / "result.txt").read_text() == "second"
    assert not old.exists() and not new.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]

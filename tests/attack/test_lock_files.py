"""The lock file beside an output folder is the tool's own regular file: a symbolic link,
a hard link or a FIFO in its place is refused in one line, and what it points to is
left untouched (the lock journals the run's siblings, so it is written)."""

from __future__ import annotations

import os

import pytest

from runtime.base.errors import FormationError
from runtime.base.owned_dir import owned_dir


def _run(out) -> None:
    with owned_dir(out, command="formation test") as staging:
        (staging / "result.txt").write_text("new")


@pytest.mark.parametrize("kind", ["symlink", "hardlink", "fifo"])
def test_a_foreign_lock_file_is_refused_and_left_alone(tmp_path, kind) -> None:
    precious = tmp_path / "precious.txt"
    precious.write_text("the user's\n")
    lock = tmp_path / ".run.lock"
    if kind == "symlink":
        lock.symlink_to(precious)
    elif kind == "hardlink":
        os.link(precious, lock)
    else:
        os.mkfifo(lock)
    with pytest.raises(FormationError, match="lock"):
        _run(tmp_path / "run")
    assert precious.read_text() == "the user's\n"
    assert not (tmp_path / "run").exists()

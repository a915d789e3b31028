"""Errors meant for the user: the CLI prints them as one line, no traceback."""

from __future__ import annotations


class FormationError(Exception):
    """A user-facing error (bad file, bad value, failed build). Exit code 2 by default."""

    exit_code = 2


class InputFileError(FormationError):
    """A malformed model or scenario file: the message names the file and the key
    (and ``line`` is the line of a TOML syntax error, where the parser names one)."""

    def __init__(self, path: object, key: str, problem: str) -> None:
        self.path = str(path)
        self.key = key
        self.problem = problem
        self.line: int | None = None
        super().__init__(f"{self.path}: key {key!r}: {problem}")

"""A campaign's rows on disk: batches of a journal while it runs, runs.parquet at the end.

While a campaign runs, its rows are flushed in batches to a journal beside the output
folder, ``.<out name>.campaign-journal/`` (a private sibling of the folder the tool
owns, like its lock): each batch is a Parquet file written under a temporary name and
renamed into place, so a batch is on disk whole or not at all and a crash loses at most
the batch being filled. When the campaign completes, every row goes to ``runs.parquet``
in the output folder (written through :func:`runtime.base.owned_dir.owned_dir`) and the
journal is removed. A restarted campaign reads the journal and the output folder's
``runs.parquet`` and runs only the rows whose run key neither holds.

Columns are typed from their values: ``point``, ``draw``, ``seed`` int64, booleans
bool, text string, every other column float64 (a run that raised has nulls there).
"""

from __future__ import annotations

import os
import secrets
import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from runtime.base.errors import FormationError

RUNS = "runs.parquet"
_INTS = ("point", "draw", "seed")
_TEXT = ("run_key", "controller", "backend", "plant", "stop_reason", "error")


def journal_dir(out: Path) -> Path:
    """The journal of the campaign writing ``out``: ``.<name>.campaign-journal`` beside it."""
    real = Path(os.path.realpath(out))
    return real.with_name(f".{real.name}.campaign-journal")


def _type(name: str, values: list[object]) -> pa.DataType:
    present = [v for v in values if v is not None]
    if name in _INTS:
        return pa.int64()
    if name in _TEXT or any(isinstance(v, str) for v in present):
        return pa.string()
    if present and all(isinstance(v, bool) for v in present):
        return pa.bool_()
    return pa.float64()


def table_of(rows: list[dict[str, object]]) -> pa.Table:
    """The Arrow table of ``rows`` (columns in first-seen order, typed as the module says)."""
    names: dict[str, None] = {}
    for row in rows:
        names |= dict.fromkeys(row)
    columns = {}
    for name in names:
        values = [row.get(name) for row in rows]
        kind = _type(name, values)
        if kind == pa.string():
            values = [None if v is None else str(v) for v in values]
        columns[name] = pa.array(values, type=kind)
    return pa.table(columns)


def write_parquet(rows: list[dict[str, object]], path: Path) -> None:
    """``rows`` as one Parquet file at ``path``, renamed into place when complete."""
    tmp = path.with_name(f".{path.name}.tmp-{secrets.token_hex(4)}")
    try:
        pq.write_table(table_of(rows), tmp, compression="zstd")
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise FormationError(f"cannot write {path}: {exc.strerror or exc}") from None


def read_rows(path: Path) -> list[dict[str, object]]:
    """The rows of a Parquet file (``[]`` when it is missing or unreadable)."""
    try:
        return pq.read_table(path).to_pylist()
    except (OSError, pa.ArrowException):
        return []


class Journal:
    """The batches of one campaign's output folder (module docstring)."""

    def __init__(self, out: Path) -> None:
        self.folder = journal_dir(out)
        self.count = len(self.batches())

    def batches(self) -> list[Path]:
        return sorted(self.folder.glob("batch-*.parquet")) if self.folder.is_dir() else []

    def rows(self) -> list[dict[str, object]]:
        return [row for path in self.batches() for row in read_rows(path)]

    def write(self, rows: list[dict[str, object]]) -> None:
        """Flush one batch."""
        if not rows:
            return
        try:
            self.folder.mkdir(exist_ok=True)
        except OSError as exc:
            raise FormationError(f"cannot write {self.folder}: {exc.strerror}") from None
        self.count += 1
        write_parquet(rows, self.folder / f"batch-{self.count:06d}-{secrets.token_hex(3)}.parquet")

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)
